"""Analysis plots (PNG at 300 dpi, PDF and SVG in ``doe.stats.style``'s look): effects (normal,
half-normal, Pareto), residuals, main effects and interactions.

Effects are standardized (t = effect / se) when the model has error degrees of freedom, with the
critical t as the reference; for an unreplicated design they are the raw effects judged against
Lenth's margin of error (ME, and the simultaneous SME). Significant terms are labelled where
there is room beside their points (the largest first; the Pareto chart names every term).
A constant response (every agent at 0 %, say) has no effects to plot: ``draw_plots`` then draws
nothing and ``constant_response`` says why, for the report to print instead.
Figures use matplotlib's object API (no pyplot state), so they are safe in any process.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from matplotlib.transforms import Bbox
from scipy import stats

from doe.stats.analysis import Analysis
from doe.stats.style import BLUE, FORMATS, GREY, VERMILLION, save_figure, size, styled, wrap

SIGNIFICANT, OTHER = VERMILLION, BLUE
PLOT_NAMES = ("pareto", "normal", "half_normal", "main_effects", "interactions", "residuals")
"""File stems of the analysis plots, in the order a report shows them."""


def constant_response(y: np.ndarray, label: str) -> str | None:
    """Why a response ``y`` (one value per unit) cannot be plotted, or None when it can."""
    y = np.asarray(y, float)
    if len(y) and np.ptp(y) == 0:
        return (f"{label} is {y[0]:g} for every one of the {len(y)} agents, so every effect is "
                "zero and there is nothing to plot: no effect, main-effect, interaction or "
                "residual plot is drawn. Widen the factor ranges or train longer.")
    return None


def draw_plots(a: Analysis) -> dict[str, Figure]:
    """Every plot of an analysis, by file stem (none for a constant response)."""
    if constant_response(a.y, a.label):
        return {}
    with styled():
        figures = {
            "normal": normal_plot(a),
            "half_normal": normal_plot(a, half=True),
            "pareto": pareto_chart(a),
            "main_effects": main_effects_plot(a),
            "interactions": interaction_matrix(a),
        }
        residuals = residual_plots(a)
    if residuals is not None:
        figures["residuals"] = residuals
    return figures


def save_plots(figures: dict[str, Figure], folder: str | Path) -> list[Path]:
    """Write each figure as <stem>.png, .pdf and .svg into ``folder`` and remove the files of
    analysis plots not drawn this time; return the paths written."""
    folder = Path(folder)
    for stem in set(PLOT_NAMES) - set(figures):
        for fmt in FORMATS:
            (folder / f"{stem}.{fmt}").unlink(missing_ok=True)
    return [path for stem, fig in figures.items() for path in save_figure(fig, folder / stem)]


def _judged(a: Analysis) -> tuple[np.ndarray, list[str], np.ndarray, str, list[tuple[str, float]]]:
    """Values to plot, term names, significance, axis label and reference lines."""
    e = a.term_effects()
    sig = (e.p_value < a.options.alpha).to_numpy()
    if a.fit.df_resid == 0 and a.lenth is not None:
        return (e.effect.to_numpy(), list(e.term), sig, f"Effect ({a.label})",
                [(f"ME = {a.lenth.me:.3g}", a.lenth.me), (f"SME = {a.lenth.sme:.3g}", a.lenth.sme)])
    crit = stats.t.ppf(1 - a.options.alpha / 2, a.fit.df_resid) if a.fit.df_resid > 0 else np.nan
    return (e.t_value.to_numpy(), list(e.term), sig, f"Standardized effect ({a.label})",
            [(f"t = {crit:.3g}", crit)])


def normal_plot(a: Analysis, half: bool = False) -> Figure:
    """(Half-)normal probability plot of the effects, significant ones labelled where there is
    room beside them (``_name_points``: the largest first)."""
    values, names, sig, xlabel, refs = _judged(a)
    fig = Figure(figsize=size("one", 2.9), layout="constrained")
    ax = fig.add_subplot()
    x = np.abs(values) if half else values
    order = np.argsort(x)
    m = len(x)
    p = (np.arange(1, m + 1) - 0.5) / m
    blom = (np.arange(1, m + 1) - 0.375) / (m + 0.25)
    z = stats.norm.ppf(0.5 + p / 2) if half else stats.norm.ppf(blom)
    marks = []
    for rank, i in enumerate(order):
        ax.plot(x[i], z[rank], "s" if sig[i] else "o", color=SIGNIFICANT if sig[i] else OTHER)
        if sig[i]:
            marks.append((abs(x[i]), names[i], x[i], z[rank]))
    if m:
        slope = a.lenth.pse if (a.fit.df_resid == 0 and a.lenth is not None) else 1.0
        zz = np.linspace(0 if half else z.min(), z.max(), 2)
        ax.plot(slope * zz, zz, "--", color=GREY, lw=0.8, label="no effect")
        for (text, value), style in zip(refs, (":", "-.")):
            if np.isfinite(value):
                ax.axvline(value, color=GREY, lw=0.8, ls=style, label=text)
                if not half:
                    ax.axvline(-value, color=GREY, lw=0.8, ls=style)
        ax.legend(loc="lower right")
    ax.set_xlabel(wrap(("|" + xlabel + "|") if half else xlabel, fig.get_figwidth() - 0.6, 8))
    ax.set_ylabel("Half-normal score" if half else "Normal score")
    kind = "Half-normal" if half else "Normal"
    ax.set_title(f"{kind} plot of the effects (alpha = {a.options.alpha})")
    _name_points(fig, ax, [(n, u, v) for _, n, u, v in sorted(marks, reverse=True)],
                 np.column_stack([x[order], z]))
    return fig


SHIFTS = (0, 3, -3, 6, -6)  # points up (+) or down from a mark: still beside it


def _name_points(fig: Figure, ax: Axes, marks: list[tuple[str, float, float]],
                 points: np.ndarray) -> None:
    """Name each mark (name, x, y; the most important first) where its label fits inside the
    axes clear of the labels placed before, the legend and every point: right of its point, else
    left, nudged up or down by up to ``SHIFTS``; a mark with no room beside it stays unnamed (the
    Pareto chart names every term)."""
    if not marks:
        return
    fig.draw_without_rendering()  # the layout settled: display coordinates are final
    scale = fig.dpi / 72
    frame = ax.get_window_extent()
    legend = ax.get_legend()
    half = 2.5 * scale  # a marker's half width
    taken = [Bbox.from_extents(px - half, py - half, px + half, py + half)
             for px, py in ax.transData.transform(points)]
    if legend is not None:
        taken.append(legend.get_window_extent())
    for name, x, y in marks:
        probe = ax.annotate(name, (x, y), xytext=(5, 0), textcoords="offset points",
                            va="center")
        box = probe.get_window_extent()
        probe.remove()
        px, py = ax.transData.transform((x, y))
        for dy, right in itertools.product(SHIFTS, (True, False)):
            x0 = px + 5 * scale if right else px - 5 * scale - box.width
            here = Bbox.from_bounds(x0, py + dy * scale - box.height / 2, box.width, box.height)
            inside = frame.x0 <= here.x0 and here.x1 <= frame.x1 and frame.y0 <= here.y0 \
                and here.y1 <= frame.y1
            if inside and not any(here.overlaps(t) for t in taken):
                ax.annotate(name, (x, y), xytext=(5 if right else -5, dy),
                            textcoords="offset points", va="center",
                            ha="left" if right else "right", color=SIGNIFICANT)
                taken.append(here.padded(1.5 * scale))
                break


def pareto_chart(a: Analysis) -> Figure:
    """Bars of |effect| (largest on top) with the critical line(s)."""
    values, names, sig, xlabel, refs = _judged(a)
    order = np.argsort(np.abs(values))
    fig = Figure(figsize=size("one", max(2.2, 0.16 * len(values) + 0.9)), layout="constrained")
    ax = fig.add_subplot()
    ax.barh(np.arange(len(order)), np.abs(values[order]),
            color=[SIGNIFICANT if sig[i] else OTHER for i in order])
    ax.set_yticks(np.arange(len(order)), [names[i] for i in order])
    for (text, value), style in zip(refs, ("-", "--")):
        if np.isfinite(value):
            ax.axvline(value, color="black", lw=1, ls=style, label=text)
    if refs and any(np.isfinite(v) for _, v in refs):
        ax.legend(loc="lower right")
    ax.grid(axis="y", visible=False)
    ax.set_xlabel(wrap("|" + xlabel + "|", fig.get_figwidth() - 0.9, 8))
    ax.set_title(f"Pareto chart of the effects (alpha = {a.options.alpha})")
    return fig


def residual_plots(a: Analysis) -> Figure | None:
    """Four in one: normal probability, versus fits, histogram, versus order (None: no error df)."""
    fit = a.fit if a.fit.df_resid > 0 else a.final
    if fit.df_resid <= 0:
        return None
    resid, fitted = fit.resid, fit.fitted
    fig = Figure(figsize=size("two", 4.6), layout="constrained")
    axes = fig.subplots(2, 2)
    (osm, osr), (slope, intercept, _) = stats.probplot(resid)
    axes[0, 0].plot(osr, osm, "o", color=OTHER)
    axes[0, 0].plot(slope * osm + intercept, osm, "--", color=GREY)
    axes[0, 0].set(title="Normal probability plot", xlabel="Residual", ylabel="Normal score")
    axes[0, 1].plot(fitted, resid, "o", color=OTHER)
    axes[0, 1].axhline(0, color=GREY, ls="--")
    axes[0, 1].set(title="Versus fits", xlabel="Fitted value", ylabel="Residual")
    axes[1, 0].hist(resid, bins="auto", color=OTHER, edgecolor="white")
    axes[1, 0].yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[1, 0].set(title="Histogram", xlabel="Residual", ylabel="Frequency")
    order = np.argsort(a.data.order, kind="stable")
    axes[1, 1].plot(np.arange(1, len(resid) + 1), resid[order], "o-", color=OTHER)
    axes[1, 1].axhline(0, color=GREY, ls="--")
    axes[1, 1].xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    axes[1, 1].set(title="Versus order", xlabel="Run order", ylabel="Residual")
    fig.suptitle(wrap(f"Residual plots for {a.label}", fig.get_figwidth() - 0.1, 9))
    return fig


def _mean_at(a: Analysis, mask: np.ndarray) -> float:
    return float(a.y[mask].mean()) if mask.any() else np.nan


def main_effects_plot(a: Analysis) -> Figure:
    """Mean response at each factor's low and high level (center-point mean marked)."""
    k = len(a.factors)
    cols = min(k, 5)
    rows = -(-k // cols)
    fig = Figure(figsize=size("two" if cols > 2 else "one", 1.9 * rows + 0.5),
                 layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharey=True, squeeze=False)).ravel()
    corner = ~a.data.center
    for j, ax in enumerate(axes):
        if j >= k:
            ax.set_visible(False)
            continue
        x = a.data.coded[:, j]
        means = [_mean_at(a, corner & (x == v)) for v in (-1, 1)]
        ax.plot([-1, 1], means, "o-", color=OTHER)
        if a.data.center.any():
            ax.plot([0], [_mean_at(a, a.data.center)], "D", color=SIGNIFICANT, label="center")
        ax.axhline(a.y.mean(), color=GREY, ls="--", lw=0.8)
        low, high = a.data.levels[j]
        ax.set_xticks([-1, 1], [f"{low:g}", f"{high:g}"])
        ax.set_xlim(-1.4, 1.4)
        ax.set_title(a.factors[j])
    axes[0].set_ylabel(wrap(f"Mean of {a.label}", 1.7 * rows, 8))
    fig.suptitle(wrap(f"Main effects plot (data means of {a.label})", fig.get_figwidth() - 0.1, 9))
    return fig


def interaction_matrix(a: Analysis) -> Figure:
    """Per pair (row factor i, column factor j): mean response versus j, one line per level of i."""
    k = len(a.factors)
    n = max(k - 1, 1)
    width: Literal["one", "two"] = "two" if n > 2 else "one"
    fig = Figure(figsize=size(width, size(width, 0)[0] * 0.85 * n / max(n, 2)),
                 layout="constrained")
    axes = fig.subplots(n, n, sharey=True, squeeze=False)
    corner = ~a.data.center
    for i, j in itertools.product(range(n), range(1, k)):
        ax = axes[i, j - 1]
        if i >= j:
            ax.set_visible(False)
            continue
        xi, xj = a.data.coded[:, i], a.data.coded[:, j]
        for level, style in ((-1, "o--"), (1, "s-")):
            means = [_mean_at(a, corner & (xi == level) & (xj == v)) for v in (-1, 1)]
            ax.plot([-1, 1], means, style, color=OTHER if level < 0 else SIGNIFICANT,
                    label=f"{a.factors[i]} {a.data.levels[i][0 if level < 0 else 1]:g}")
        low, high = a.data.levels[j]
        ax.set_xticks([-1, 1], [f"{low:g}", f"{high:g}"])
        ax.set_xlim(-1.4, 1.4)
        if i == 0:
            ax.set_title(a.factors[j])
        if j == i + 1:
            ax.legend(loc="best", fontsize=6)
            ax.set_ylabel(a.factors[i])
            ax.tick_params(labelleft=True)
    fig.suptitle(wrap(f"Interaction plot matrix (data means of {a.label})",
                      fig.get_figwidth() - 0.1, 9))
    return fig
