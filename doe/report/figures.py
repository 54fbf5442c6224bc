"""The report's own figures: the learning curves of the runs as small multiples (one panel per
design point, shared axes), a response of the agents at each design point (success_rate beside
the baselines', and the analysed response where it is another), and a policy's trajectories in
the test scenario and every maze (an overview of all scenarios, one figure per scenario and, on
request, an animated GIF per scenario).

A design point (``design_points``) gathers its replicates, and every centre point, into one
column or panel, labelled by its number in standard order within a replicate (C: the centre) and
its coded levels as signs (+ - + - -); so a 102-run study shows 33 columns, with tick labels
thinned until none overlap, and its panels' titles sized to their width. Each figure reads at
both widths (``width``: one column, 3.5 in; two, 7.16 in), at 8 runs as at 102.

Figures use matplotlib's object API (no pyplot state) in ``doe.stats.style``'s look and are saved
as PNG (300 dpi), PDF and SVG; scenes are drawn with ``sim.render.draw``, so they look like every
other picture of a world.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, MaxNLocator

from agent.config import TrainConfig
from agent.evaluate import ProgressFn
from doe.run.jobs import Job
from doe.stats.style import (
    BLACK,
    BLUE,
    GREY,
    HINTED,
    MINUS,
    PALETTE,
    WIDTHS,
    overlapping,
    save_figure,
    size,
    styled,
    text_width,
    wrap,
)
from navdoe.atomic import write_with
from sim import list_scenarios, load_scenario, render
from sim.episode import Episode

TRAJECTORIES = "trajectories"  # stem of the overview figure
TRAJECTORY_CSV = "trajectories.csv"
MAP_SUFFIX = "_map"  # <scenario>_map.png: the map a navigated episode built (nav.planner: map)
CURVES = {"success_rate": ("learning_success", "training success (%)"),
          "mean_return": ("learning_return", "mean return")}
"""Learning-curve figures: the train_log.csv column, its figure stem and axis label."""
SUCCESS = "success"  # stem of the agents-and-baselines figure (success_rate on the test scenario)

Width = Literal["one", "two"]
CENTRE = "C"  # the label of the centre points, merged into one design point


class Levels(Protocol):
    """A factor's two levels (``doe.design.spec.Factor``)."""

    @property
    def low(self) -> float: ...

    @property
    def high(self) -> float: ...


@dataclass(frozen=True)
class DesignPoint:
    """The jobs at one setting of the factors: its label (the design point's number in standard
    order within a replicate; ``CENTRE`` for the centre points, all merged into one), its coded
    levels and its jobs (by replicate)."""

    label: str
    coded: tuple[float, ...]
    jobs: tuple[Job, ...]

    def signs(self, sep: str = " ") -> str:
        """The coded levels as signs (``level_sign``), joined by ``sep``."""
        return sep.join(level_sign(c) for c in self.coded)


def level_sign(coded: float) -> str:
    """A coded level as a sign: +, \u2212 or 0 for +1, -1 and 0; +\u03b1 or \u2212\u03b1 beyond the
    cube (an axial point); any other level with two digits."""
    if abs(coded) < 1e-9:
        return "0"
    sign = "+" if coded > 0 else MINUS
    if abs(abs(coded) - 1) < 1e-6:
        return sign
    return f"{sign}\u03b1" if abs(coded) > 1 else f"{sign}{abs(coded):.2g}"


def design_points(jobs: Iterable[Job], factors: Mapping[str, Levels]) -> list[DesignPoint]:
    """The jobs grouped by their factor levels, in standard order of the points (replicates of a
    point, and every centre point, in one group)."""
    groups: dict[tuple[float, ...], list[Job]] = {}
    for job in sorted(jobs, key=lambda j: (j.point, j.replicate)):
        coded = tuple(round((job.levels[n] - (f.low + f.high) / 2) / ((f.high - f.low) / 2), 6)
                      for n, f in factors.items())
        groups.setdefault(coded, []).append(job)
    return [DesignPoint(CENTRE if all(j.center_point for j in js) else str(js[0].point), coded,
                        tuple(sorted(js, key=lambda j: (j.replicate, j.point))))
            for coded, js in groups.items()]


def _steps(value: float, _: object) -> str:
    """An env-step tick label: 150k for 150000."""
    return f"{value / 1000:g}k" if abs(value) >= 1000 else f"{value:g}"


def learning_curves(logs: Sequence[tuple[Job, pd.DataFrame]], column: str,
                    factors: Mapping[str, Levels], width: Width = "two") -> Figure:
    """``column`` of every run's training log against env steps: one panel per design point
    (``design_points``: its replicates as lines of their own colour; the centre points together),
    titled with the point's label and coded levels, all panels on shared axes."""
    points = design_points([job for job, _ in logs], factors)
    log_of = {job.job_id: log for job, log in logs}
    n = len(points)
    most = min(n, 4 if n <= 16 else 8)
    usable = (WIDTHS[width] - 0.55) * 72  # points across the panels, less the axis labels
    for fontsize, sep in ((6.5, " "), (6.0, " "), (5.5, "")):  # the largest titles that fit
        titles = [f"{p.label}: {p.signs(sep)}" for p in points]
        need = HINTED * max(text_width(t, fontsize) for t in titles) + 5
        cols = next((c for c in range(most, 0, -1) if usable / c >= need), 1)
        if cols == most:
            break
    rows = math.ceil(n / cols)
    panel = usable / cols / 72  # inches
    _, label = CURVES[column]
    replicates = sorted({job.replicate for job, _ in logs})
    colors = dict(zip(replicates, itertools.cycle(PALETTE)))
    centre = f" ({CENTRE}: the centre points)" if any(p.label == CENTRE for p in points) else ""
    title = wrap(f"Rolling {label} of {len(logs)} runs at {n} design points; panel: the point"
                 f"{centre} and the coded levels of {' '.join(factors)}", WIDTHS[width] - 0.1, 9)
    ticks = 7 if fontsize > 6 else fontsize
    # the title and the replicates' legend above the panels (constrained layout would lay an
    # outside figure legend over the title)
    head = (title.count("\n") + 1) * 9 * 1.25 / 72 + (0.2 if len(replicates) > 1 else 0) + 0.06
    body = max(0.35 + min(1.1, max(0.75, 1.2 * panel)) * rows,  # the y label fits beside
               text_width(label, 8) / 72 + 0.45)
    with styled():
        fig = Figure(figsize=size(width, head + body), layout="constrained")
        parts = fig.subfigures(2, 1, height_ratios=[head, body])
        assert isinstance(parts, np.ndarray)  # two of them
        top, low = parts
        axes = np.atleast_1d(low.subplots(rows, cols, sharex=True, sharey=True,
                                          squeeze=False)).ravel()
        for ax, point, text in zip(axes, points, titles):
            for job in point.jobs:
                log = log_of[job.job_id]
                ax.plot(log.env_steps, log[column], color=colors[job.replicate], lw=0.8)
            ax.set_title(text, fontsize=fontsize, pad=2)
            ax.tick_params(labelsize=ticks, pad=1.5)
        for k, ax in enumerate(axes):
            if k >= n:
                ax.set_visible(False)
            elif k + cols >= n:  # nothing below it: its column's env-step labels
                ax.xaxis.set_tick_params(labelbottom=True)
        last = max(float(log.env_steps.max()) for _, log in logs)
        axes[0].set_xlim(-0.07 * last, 1.07 * last)  # end labels clear of the next panel's
        if panel < 0.7:  # a narrow panel: its first and last step alone
            axes[0].set_xticks([0, last])
        else:
            axes[0].xaxis.set_major_locator(MaxNLocator(nbins=3, steps=[1, 1.5, 3, 5, 10]))
        axes[0].xaxis.set_major_formatter(FuncFormatter(_steps))
        if column == "success_rate":
            axes[0].set_ylim(-3, 103)
            axes[0].set_yticks([0, 50, 100])
        else:
            axes[0].yaxis.set_major_locator(MaxNLocator(nbins=3))
        low.supxlabel("env steps")
        low.supylabel(label)
        top.suptitle(title, y=1, va="top")
        if len(replicates) > 1:
            top.legend([Line2D([], [], color=colors[r], lw=1) for r in replicates],
                       [f"replicate {r}" for r in replicates], loc="lower center",
                       ncols=len(replicates), fontsize=ticks, handlelength=1.5,
                       borderaxespad=0.1)
    return fig


def _sparse_labels(fig: Figure, ax: Axes, labels: Sequence[str]) -> None:
    """Tick marks at every position of ``ax``'s x axis and labels at as many as fit: the
    non-numbers (the centre), the numbers that are multiples of the smallest step at which no two
    labels overlap (and 1, where it stands apart)."""
    ax.set_xticks(range(len(labels)), minor=True)
    for step in (1, 2, 4, 5, 10, 20, 25, 50, 100, 200, 500, 1000):
        shown = [i for i, t in enumerate(labels)
                 if not t.isdigit() or int(t) % step == 0 or (int(t) == 1 and step >= 4)]
        ax.set_xticks(shown, [labels[i] for i in shown])
        fig.draw_without_rendering()
        if not overlapping(ax.get_xticklabels(), pad=1.0):
            return


def points_figure(points: Sequence[DesignPoint], values: pd.DataFrame, factors: Sequence[str],
                  ylabel: str, title: str, baselines: pd.DataFrame | None = None,
                  width: Width = "two", percent: bool = True) -> Figure:
    """One column per design point (``design_points``): its agents side by side (``values``,
    ``agent_values``' frame: each with its interval where it has one) and their mean (a black
    bar); below, the point's coded levels (a row per factor: + high, \u2212 low, a dot the
    centre, thick: axial). ``baselines`` (rows: ``policy``, ``value``, ``low``, ``high``) are
    dashed lines with their interval shaded across the points."""
    n, k = len(points), len(factors)
    cell = (WIDTHS[width] - 0.7) * 72 / max(n, 1)  # points across one design point
    intervals = bool(values[["low", "high"]].notna().any().any())
    with styled():
        main = 1.9 if width == "two" else 1.7
        levels = 0.15 * k + 0.05  # rows clear of each other at 7 pt
        fig = Figure(figsize=size(width, main + levels + 1.0), layout="constrained")
        ax, grid = fig.subplots(2, 1, sharex=True, height_ratios=[main, levels])
        for (_, row), color in zip(() if baselines is None else baselines.iterrows(),
                                   PALETTE[1:]):
            ax.axhspan(row.low, row.high, color=color, alpha=0.15, lw=0)
            ax.axhline(row.value, color=color, lw=1.1, ls="--",
                       label=f"{row.policy}: {row.value:.1f}" + ("%" if percent else ""))
        of = dict(zip(values.index, values[["value", "low", "high"]].to_numpy(float)))
        x: list[float] = []
        rows: list[np.ndarray] = []
        means = []
        for i, point in enumerate(points):
            found = [of[key] for key in ((j.std_order, j.seed) for j in point.jobs) if key in of]
            step = min(0.2, 0.7 / max(len(found), 1))
            x += list(i + (np.arange(len(found)) - (len(found) - 1) / 2) * step)
            rows += found
            means.append(float(np.mean([r[0] for r in found])) if found else math.nan)
        table = np.array(rows, float).reshape(-1, 3)
        y = table[:, 0]
        ms = float(np.clip(0.4 * cell, 1.6, 3.5))
        if intervals:
            err = np.nan_to_num(np.stack([y - table[:, 1], table[:, 2] - y]))
            ax.errorbar(x, y, yerr=err, fmt="o", ms=ms, color=BLUE, lw=0.6, capsize=0,
                        label="agents (Wilson 95%)")
        else:
            ax.plot(x, y, "o", ms=ms, color=BLUE, label="agents")
        ax.plot(range(n), means, "_", ms=float(np.clip(0.85 * cell, 4, 10)), mew=1.3,
                color=BLACK, label="mean of a design point")
        if percent:
            ax.set_ylim(-3, 103)
        ax.grid(axis="x", visible=False)
        ax.set_ylabel(wrap(ylabel, main - 0.2, 8))
        ax.tick_params(axis="x", which="both", length=0)
        glyph = float(np.clip(0.55 * cell, 2.5, 5.0))  # a gap between neighbours' signs
        for i in range(1, n, 2):  # every other point shaded, to follow a column down
            for a in (ax, grid):
                a.axvspan(i - 0.5, i + 0.5, color=GREY, alpha=0.08, lw=0, zorder=0)
        for j in range(k):
            line = k - 1 - j
            coded = np.array([p.coded[j] for p in points], float)
            for mask, marker, mew in ((coded > 0, "+", 0.9), (coded < 0, "_", 0.9)):
                for axial in (False, True):
                    at = np.flatnonzero(mask & ((np.abs(coded) > 1 + 1e-6) == axial))
                    grid.plot(at, [line] * len(at), ls="none", marker=marker, color=BLACK,
                              ms=glyph * (1.3 if axial else 1), mew=mew * (2 if axial else 1))
            at = np.flatnonzero(np.abs(coded) < 1e-9)
            grid.plot(at, [line] * len(at), ls="none", marker="o", color=GREY, ms=glyph * 0.35)
        grid.set_yticks(range(k), list(reversed(factors)))
        grid.set_ylim(-0.6, k - 0.4)
        grid.set_xlim(-0.6, n - 0.4)
        grid.grid(False)
        grid.tick_params(axis="y", length=0)
        grid.tick_params(axis="x", which="minor", length=1.5)
        centre = f"; {CENTRE}: the centre points" if any(p.label == CENTRE for p in points) else ""
        grid.set_xlabel(wrap(f"design point (standard order in a replicate{centre}) and its "
                             "coded levels", WIDTHS[width] - 0.8, 8))
        handles, labels = ax.get_legend_handles_labels()  # above the axes, below the title
        ax.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 1.0),
                  ncols=2 if width == "one" else 4, handlelength=1.6, columnspacing=1.2,
                  borderaxespad=0.3)
        fig.suptitle(wrap(title, WIDTHS[width] - 0.1, 9))
        _sparse_labels(fig, grid, [p.label for p in points])
    return fig


def trajectory_scenarios(config: TrainConfig) -> list[str]:
    """The evaluation scenario, then every built-in scenario but the training one."""
    others = [s for s in list_scenarios() if s not in (config.scenario.train, config.scenario.eval)]
    return [config.scenario.eval, *others]


def draw_episodes(ax: Axes, scenario: str, episodes: Sequence[Episode],
                  width: float | None = None, fontsize: float = 8) -> None:
    """A scenario with the robot's paths, the moving obstacles' tracks in the first episode and
    the obstacles where that episode ended; its title (each episode's outcome) wrapped to
    ``width`` inches where given."""
    sc = load_scenario(scenario)
    first = episodes[0]
    render.draw(ax, sc, first.obstacle_positions[-1], [e.poses[:, :2] for e in episodes])
    for m in range(first.obstacle_positions.shape[1]):
        track = first.obstacle_positions[:, m]
        ax.plot(track[:, 0], track[:, 1], color=render.MOVING, lw=1, alpha=0.8, zorder=3)
    outcomes = ", ".join(f"{e.outcome} ({len(e.rewards)} steps)" for e in episodes)
    title = f"{Path(scenario).stem}: {outcomes}"
    ax.set_title(title if width is None else wrap(title, width, fontsize), fontsize=fontsize)


def scenario_figure(scenario: str, episodes: Sequence[Episode], title: str) -> Figure:
    """One scenario at the width of a two-column figure: its own page of the report."""
    with styled():
        fig = Figure(figsize=size("two", 4.6), layout="constrained")
        draw_episodes(fig.add_subplot(), scenario, episodes, WIDTHS["two"] - 0.5)
        fig.suptitle(wrap(title, WIDTHS["two"] - 0.1, 9))
    return fig


def trajectory_panels(rollouts: dict[str, list[Episode]], title: str) -> Figure:
    """One panel per scenario, three to a row."""
    cols = min(3, len(rollouts))
    rows = math.ceil(len(rollouts) / cols)
    with styled():
        fig = Figure(figsize=size("two", 0.3 + 1.65 * rows), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
        for ax, (scenario, episodes) in zip(axes, rollouts.items()):
            draw_episodes(ax, scenario, episodes, WIDTHS["two"] / cols - 0.15, 7)
            ax.tick_params(labelsize=6)
            ax.set_xlabel(ax.get_xlabel(), fontsize=6)
            ax.set_ylabel(ax.get_ylabel(), fontsize=6)
        for ax in axes[len(rollouts):]:
            ax.set_visible(False)
        fig.suptitle(wrap(title, WIDTHS["two"] - 0.1, 9))
    return fig


def trajectory_figures(
    policy_dir: str | Path,
    out: str | Path,
    episodes: int = 1,
    gif: bool = False,
    scenarios: Sequence[str] | None = None,
    progress: ProgressFn | None = None,
) -> list[Path]:
    """Roll the policy in ``policy_dir`` out on ``scenarios`` (names or YAML files; default
    ``trajectory_scenarios``) and write ``trajectories.png|pdf|svg`` (all panels),
    ``<scenario>.png|pdf|svg`` (and ``<scenario>.gif`` of the first episode with ``gif``; under
    a ``nav.planner``, ``<scenario>_map.png``: the map the first episode built, its last plan and
    waypoints, as `doe rollout` draws it) and ``trajectories.csv`` (scenario, episode, outcome,
    steps, path_length) into ``out``; return the paths written (the overview's PNG first)."""
    from agent.evaluate import agent_policy
    from agent.policy import load_policy
    from agent.rollout import navigation_rollout, rollout

    net, config = load_policy(policy_dir)
    act = agent_policy(net, config)
    out = Path(out)
    scenarios = list(scenarios or trajectory_scenarios(config))
    for scenario in scenarios:  # every one loads before anything is written
        load_scenario(scenario, config.env.robot.radius)
    weights = ", ".join(f"{w:g}" for w in config.reward.weights())
    title = f"{Path(policy_dir).resolve().name}: a = ({weights}), seed {config.seed}"
    rollouts, written = {}, []
    for k, scenario in enumerate(scenarios):
        recorded = rollout(act, config, scenario, episodes)
        name = Path(scenario).stem
        rollouts[scenario] = recorded
        written += save_figure(scenario_figure(scenario, recorded, title), out / name)
        if gif:
            first = recorded[0]
            render.episode_gif(load_scenario(scenario), out / f"{name}.gif", first.poses,
                               first.obstacle_positions, first.ranges)
            written.append(out / f"{name}.gif")
        if config.nav.planner != "none":
            navigation_rollout(act, config, scenario, out / f"{name}{MAP_SUFFIX}.png",
                               title=f"{name}: map built online, last plan, waypoints")
            written.append(out / f"{name}{MAP_SUFFIX}.png")
        if progress:
            progress("trajectories", k + 1, len(scenarios))
    written[:0] = save_figure(trajectory_panels(rollouts, title), out / TRAJECTORIES)
    table = pd.DataFrame([{"scenario": Path(s).stem, "episode": i, "outcome": e.outcome,
                           "steps": len(e.rewards), "path_length": e.path_length}
                          for s, recorded in rollouts.items() for i, e in enumerate(recorded)])
    write_with(out / TRAJECTORY_CSV, lambda p: table.to_csv(p, index=False))
    return [*written, out / TRAJECTORY_CSV]
