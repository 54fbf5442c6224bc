"""The report's own figures: the learning curves of the runs as small multiples (one panel per
design point, shared axes), the agents' success rates beside the baselines', and a policy's
trajectories in the test scenario and every maze (an overview of all scenarios, one figure per
scenario and, on request, an animated GIF per scenario).

Figures use matplotlib's object API (no pyplot state) in ``doe.stats.style``'s look and are saved
as PNG (300 dpi), PDF and SVG; scenes are drawn with ``sim.render.draw``, so they look like every
other picture of a world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from agent.config import TrainConfig
from agent.evaluate import ProgressFn
from doe.run.jobs import Job
from doe.stats.style import PALETTE, save_figure, size, styled
from navdoe.atomic import write_with
from sim import list_scenarios, load_scenario, render
from sim.episode import Episode

TRAJECTORIES = "trajectories"  # stem of the overview figure
TRAJECTORY_CSV = "trajectories.csv"
MAP_SUFFIX = "_map"  # <scenario>_map.png: the map a navigated episode built (nav.planner: map)
CURVES = {"success_rate": ("learning_success", "training success (%)"),
          "mean_return": ("learning_return", "mean return")}
"""Learning-curve figures: the train_log.csv column, its figure stem and axis label."""


def learning_curves(logs: Sequence[tuple[Job, pd.DataFrame]], column: str) -> Figure:
    """``column`` of every run's training log against env steps: one panel per design point
    (its replicates as lines of their own colour), all panels on shared axes."""
    points: dict[int, list[tuple[Job, pd.DataFrame]]] = {}
    for job, log in logs:
        points.setdefault(job.point, []).append((job, log))
    cols = min(len(points), 8 if len(points) > 16 else 4)
    rows = math.ceil(len(points) / cols)
    _, label = CURVES[column]
    with styled():
        fig = Figure(figsize=size("two", 0.7 + 1.25 * rows), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True,
                                          squeeze=False)).ravel()
        for ax, runs in zip(axes, points.values()):
            job = runs[0][0]
            for (run, log), color in zip(runs, PALETTE):
                ax.plot(log.env_steps, log[column], color=color, lw=0.9,
                        label=f"replicate {run.replicate}")
            levels = ", ".join(f"{k}={v:g}" for k, v in job.levels.items())
            name = "center" if job.center_point else f"std {job.std_order}"
            ax.set_title(f"{name}: {levels}", fontsize=5.5 if cols > 4 else 6.5)
            ax.tick_params(labelsize=5.5 if cols > 4 else 6.5)
        for ax in axes[len(points):]:
            ax.set_visible(False)
        if column == "success_rate":
            axes[0].set_ylim(-3, 103)
        fig.supxlabel("env steps")
        fig.supylabel(label)
        replicates = max(len(r) for r in points.values())
        if replicates > 1:
            axes[0].legend(fontsize=5.5)
        fig.suptitle(f"Rolling {label} of {len(logs)} runs at {len(points)} design points"
                     + (f" (one line per replicate, up to {replicates})" if replicates > 1
                        else ""))
    return fig


SUCCESS = "success"  # stem of the agents-and-baselines figure


def success_figure(table: pd.DataFrame) -> Figure:
    """The results table's rows (``doe.report.tables.results_table`` with baselines): each
    agent's mean success rate with its Wilson 95% interval at its design point, and each
    baseline as a horizontal line with its interval as a band across the design points."""
    agents = table[table.policy == "agent"].reset_index(drop=True)
    baselines = table[table.policy != "agent"]
    points = sorted(agents.std_order.unique())
    x = agents.std_order.map({p: i for i, p in enumerate(points)}).to_numpy(float)
    if agents.std_order.duplicated().any():  # replicates side by side
        x += agents.groupby("std_order").cumcount().to_numpy() * 0.15
    with styled():
        fig = Figure(figsize=size("two", 2.8), layout="constrained")
        ax = fig.add_subplot()
        for (_, row), color in zip(baselines.iterrows(), PALETTE[1:]):
            ax.axhspan(row.wilson_low, row.wilson_high, color=color, alpha=0.15, lw=0)
            ax.axhline(row.success_rate_mean, color=color, lw=1.2, ls="--",
                       label=f"{row.policy}: {row.success_rate_mean:.1f}%")
        mean = agents.success_rate_mean.to_numpy()
        ax.errorbar(x, mean, yerr=[mean - agents.wilson_low, agents.wilson_high - mean],
                    fmt="o", color=PALETTE[0], capsize=2, label="agents (Wilson 95%)")
        ax.set_xticks(range(len(points)), [f"{int(p)}" for p in points])
        ax.set_xlabel("design point (std order)")
        ax.set_ylabel("success rate on the test scenario (%)")
        ax.set_ylim(-3, 103)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), borderaxespad=0)
    return fig


def trajectory_scenarios(config: TrainConfig) -> list[str]:
    """The evaluation scenario, then every built-in scenario but the training one."""
    others = [s for s in list_scenarios() if s not in (config.scenario.train, config.scenario.eval)]
    return [config.scenario.eval, *others]


def draw_episodes(ax: Axes, scenario: str, episodes: Sequence[Episode]) -> None:
    """A scenario with the robot's paths, the moving obstacles' tracks in the first episode and
    the obstacles where that episode ended."""
    sc = load_scenario(scenario)
    first = episodes[0]
    render.draw(ax, sc, first.obstacle_positions[-1], [e.poses[:, :2] for e in episodes])
    for m in range(first.obstacle_positions.shape[1]):
        track = first.obstacle_positions[:, m]
        ax.plot(track[:, 0], track[:, 1], color=render.MOVING, lw=1, alpha=0.8, zorder=3)
    outcomes = ", ".join(f"{e.outcome} ({len(e.rewards)} steps)" for e in episodes)
    ax.set_title(f"{Path(scenario).stem}: {outcomes}")


def scenario_figure(scenario: str, episodes: Sequence[Episode], title: str) -> Figure:
    """One scenario at the width of a two-column figure: its own page of the report."""
    with styled():
        fig = Figure(figsize=size("two", 4.6), layout="constrained")
        draw_episodes(fig.add_subplot(), scenario, episodes)
        fig.suptitle(title)
    return fig


def trajectory_panels(rollouts: dict[str, list[Episode]], title: str) -> Figure:
    """One panel per scenario, three to a row."""
    cols = min(3, len(rollouts))
    rows = math.ceil(len(rollouts) / cols)
    with styled():
        fig = Figure(figsize=size("two", 0.3 + 1.65 * rows), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
        for ax, (scenario, episodes) in zip(axes, rollouts.items()):
            draw_episodes(ax, scenario, episodes)
            ax.tick_params(labelsize=6)
            ax.set_xlabel(ax.get_xlabel(), fontsize=6)
            ax.set_ylabel(ax.get_ylabel(), fontsize=6)
        for ax in axes[len(rollouts):]:
            ax.set_visible(False)
        fig.suptitle(title)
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
