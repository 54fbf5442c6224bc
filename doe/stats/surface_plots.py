"""Plots of a second-order analysis (``doe.stats.quadratic``), in ``doe.stats.style``'s look:
for each pair of active factors a contour plot and a surface plot of the fitted response (the
other factors held at the recommendation), and the residual plots of ``doe.stats.plots``.

Axes are in actual units; the contour plot marks the design points, the stationary point and
the recommendation, and the design region's boundary.
"""

from __future__ import annotations

import itertools

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, Rectangle

from doe.stats.plots import constant_response, residual_plots
from doe.stats.quadratic import SurfaceAnalysis
from doe.stats.style import BLACK, BLUE, GREY, VERMILLION, size, styled, wrap

GRID = 61


def draw_surface_plots(a: SurfaceAnalysis) -> dict[str, Figure]:
    """Every plot of a second-order analysis, by file stem (none for a constant response)."""
    if constant_response(a.y, a.label):
        return {}
    figures: dict[str, Figure] = {}
    with styled():
        for i, j in itertools.combinations(a.active_factors(), 2):
            pair = f"{a.factors[i]}_{a.factors[j]}"
            figures[f"contour_{pair}"] = contour_plot(a, i, j)
            figures[f"surface_{pair}"] = surface_plot(a, i, j)
        residuals = residual_plots(a)  # type: ignore[arg-type]  # the same fit interface
    if residuals is not None:
        figures["residuals"] = residuals
    return figures


def _grid(a: SurfaceAnalysis, i: int, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Actual levels of factors i and j on a grid over the design's range, and the fit there."""
    reach = max(float(np.abs(a.data.coded[:, [i, j]]).max()), 1.0)
    u = np.linspace(-reach, reach, GRID)
    ci, cj = np.meshgrid(u, u)
    points = np.tile(a.recommended, (ci.size, 1))
    points[:, i], points[:, j] = ci.ravel(), cj.ravel()
    z = a.fit.mean(points).reshape(ci.shape)
    return _actual(a, i, ci), _actual(a, j, cj), z


def _actual(a: SurfaceAnalysis, j: int, coded: np.ndarray | float) -> np.ndarray:
    low, high = a.data.levels[j]
    return (low + high) / 2 + np.asarray(coded) * (high - low) / 2


def _held(a: SurfaceAnalysis, i: int, j: int) -> str:
    others = [f"{f} = {_actual(a, m, a.recommended[m]):.4g}" for m, f in enumerate(a.factors)
              if m not in (i, j)]
    return f" (held: {', '.join(others)})" if others else ""


def contour_plot(a: SurfaceAnalysis, i: int, j: int) -> Figure:
    """Contours of the fitted response over factors i and j."""
    x, y, z = _grid(a, i, j)
    fig = Figure(figsize=size("one", 3.0), layout="constrained")
    ax = fig.add_subplot()
    filled = ax.contourf(x, y, z, levels=12, cmap="viridis")
    lines = ax.contour(x, y, z, levels=12, colors="white", linewidths=0.4)
    ax.clabel(lines, fontsize=5, fmt="%.3g")
    fig.colorbar(filled, ax=ax, label=a.label)
    d = a.data.coded
    ax.plot(_actual(a, i, d[:, i]), _actual(a, j, d[:, j]), "o", color=BLACK, ms=3,
            label="design points", clip_on=False)
    center = (float(_actual(a, i, 0.0)), float(_actual(a, j, 0.0)))
    half = tuple((hi - lo) / 2 for lo, hi in (a.data.levels[i], a.data.levels[j]))
    r = a.region.radius
    width, height = 2 * r * half[0], 2 * r * half[1]
    boundary = (Rectangle((center[0] - width / 2, center[1] - height / 2), width, height)
                if a.region.shape == "cube" else Ellipse(center, width, height))
    boundary.set(fill=False, edgecolor=GREY, linestyle="--", linewidth=0.8)
    ax.add_patch(boundary)
    if a.stationary is not None and a.region.contains(a.stationary):
        ax.plot(_actual(a, i, a.stationary[i]), _actual(a, j, a.stationary[j]), "x",
                color=BLUE, ms=7, mew=1.5, label=f"stationary point ({a.kind})")
    ax.plot(_actual(a, i, a.recommended[i]), _actual(a, j, a.recommended[j]), "*",
            color=VERMILLION, ms=9, label="recommended")
    ax.legend(loc="best", fontsize=6, framealpha=0.8, frameon=True)
    ax.set(xlabel=a.factors[i], ylabel=a.factors[j])
    ax.grid(False)
    ax.set_title(wrap(f"Contour plot of {a.label}{_held(a, i, j)}", fig.get_figwidth() - 0.2, 7),
                 fontsize=7)
    return fig


def surface_plot(a: SurfaceAnalysis, i: int, j: int) -> Figure:
    """The fitted response surface over factors i and j."""
    x, y, z = _grid(a, i, j)
    fig = Figure(figsize=size("one", 3.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(x, y, z, cmap="viridis", linewidth=0, antialiased=True)
    ax.set(xlabel=a.factors[i], ylabel=a.factors[j], zlabel=a.label)
    ax.set_title(wrap(f"Surface plot of {a.label}{_held(a, i, j)}", fig.get_figwidth() - 0.2, 7),
                 fontsize=7)
    return fig

