"""The report's own figures: the learning curves of every run in one figure, and a policy's
trajectories in the test scenario and every maze (one multi-panel PNG, a PNG per scenario and,
on request, an animated GIF per scenario).

Figures use matplotlib's object API (no pyplot state); scenes are drawn with ``sim.render.draw``,
so they look like every other picture of a world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from agent.config import TrainConfig
from agent.evaluate import ProgressFn
from doe.design.spec import Job
from navdoe.atomic import write_with
from sim import list_scenarios, load_scenario, render
from sim.episode import Episode

TRAJECTORY_PNG = "trajectories.png"
TRAJECTORY_CSV = "trajectories.csv"
DPI = 110


def save_png(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG atomically; return the path."""
    write_with(path, lambda p: fig.savefig(p, format="png", dpi=DPI))
    return Path(path)


def learning_curves(logs: Sequence[tuple[Job, pd.DataFrame]]) -> Figure:
    """Rolling training success rate and mean return against env steps, one line per run."""
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    rate_ax, return_ax = fig.subplots(1, 2, sharex=True)
    colors = colormaps["viridis"](np.linspace(0, 0.9, max(1, len(logs))))
    for (job, log), color in zip(logs, colors):
        levels = ", ".join(f"{k}={v:g}" for k, v in job.levels.items())
        label = f"{job.std_order}" + (f".{job.replicate}" if job.replicate > 1 else "")
        rate_ax.plot(log.env_steps, log.success_rate, color=color, lw=1.2,
                     label=f"{label}: {levels}")
        return_ax.plot(log.env_steps, log.mean_return, color=color, lw=1.2)
    rate_ax.set_ylabel("rolling training success rate (%)")
    rate_ax.set_ylim(-2, 102)
    return_ax.set_ylabel("rolling mean return")
    for ax in (rate_ax, return_ax):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
    if logs:
        fig.legend(loc="outside lower center", ncol=min(4, len(logs)), fontsize=7,
                   title="std order: levels", title_fontsize=7)
    fig.suptitle(f"Learning curves of all {len(logs)} runs")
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
    ax.set_title(f"{Path(scenario).stem}: {outcomes}", fontsize=9)


def trajectory_panels(rollouts: dict[str, list[Episode]], title: str) -> Figure:
    """One panel per scenario."""
    cols = min(4, len(rollouts))
    rows = math.ceil(len(rollouts) / cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, (scenario, episodes) in zip(axes, rollouts.items()):
        draw_episodes(ax, scenario, episodes)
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
    ``trajectory_scenarios``) and write ``trajectories.png`` (all panels), ``<scenario>.png``
    (and ``<scenario>.gif`` of the first episode with ``gif``) and ``trajectories.csv``
    (scenario, episode, outcome, steps, path_length) into ``out``; return the paths written."""
    from agent.evaluate import greedy_policy
    from agent.policy import load_policy
    from agent.rollout import rollout

    net, config = load_policy(policy_dir)
    act = greedy_policy(net)
    out = Path(out)
    scenarios = list(scenarios or trajectory_scenarios(config))
    for scenario in scenarios:  # every one loads before anything is written
        load_scenario(scenario, config.env.robot.radius)
    rollouts, written = {}, []
    for k, scenario in enumerate(scenarios):
        recorded = rollout(act, config, scenario, episodes)
        name = Path(scenario).stem
        rollouts[scenario] = recorded
        fig = Figure(figsize=(7, 4.8), layout="constrained")
        draw_episodes(fig.add_subplot(), scenario, recorded)
        written.append(save_png(fig, out / f"{name}.png"))
        if gif:
            first = recorded[0]
            render.episode_gif(load_scenario(scenario), out / f"{name}.gif", first.poses,
                               first.obstacle_positions, first.ranges)
            written.append(out / f"{name}.gif")
        if progress:
            progress("trajectories", k + 1, len(scenarios))
    weights = ", ".join(f"{w:g}" for w in config.reward.weights())
    title = f"{Path(policy_dir).resolve().name}: a = ({weights}), seed {config.seed}"
    written.insert(0, save_png(trajectory_panels(rollouts, title), out / TRAJECTORY_PNG))
    table = pd.DataFrame([{"scenario": Path(s).stem, "episode": i, "outcome": e.outcome,
                           "steps": len(e.rewards), "path_length": e.path_length}
                          for s, recorded in rollouts.items() for i, e in enumerate(recorded)])
    write_with(out / TRAJECTORY_CSV, lambda p: table.to_csv(p, index=False))
    return [*written, out / TRAJECTORY_CSV]
