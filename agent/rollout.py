"""Roll a policy out on any scenario and draw its trajectories (PNG) or one episode (GIF)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agent.config import TrainConfig
from agent.evaluate import Policy
from agent.seeding import Stream, derive_seed
from nav import Navigator, navigated
from sim import NavEnv, render
from sim.episode import Episode, record_episode


def rollout(policy: Policy, config: TrainConfig, scenario: str, episodes: int = 1) -> list[Episode]:
    """Record ``episodes`` episodes of ``policy`` (under ``config.nav``'s planner) from
    ``scenario``'s start pose."""
    env = NavEnv(scenario, config.env.model_copy(update={"random_start": False}), config.reward)
    navigated_policy = navigated(policy, config.nav)(env)

    def act(obs: np.ndarray) -> int:
        return int(navigated_policy(obs[None], env)[0])

    return [
        record_episode(env, act, seed=derive_seed(config.seed, Stream.ROLLOUT, k))
        for k in range(episodes)
    ]


def navigation_rollout(
    policy: Policy, config: TrainConfig, scenario: str, png: str | Path, title: str | None = None
) -> Episode:
    """Roll one episode of ``policy`` out under the map planner (``config.nav``'s settings) and
    draw the map it built, its last plan, the waypoints it followed and its trajectory."""
    env = NavEnv(scenario, config.env.model_copy(update={"random_start": False}), config.reward)
    navigator = Navigator(policy, config.nav.model_copy(update={"planner": "map"}), env)
    waypoints = []

    def act(obs: np.ndarray) -> int:
        action = int(navigator(obs[None], env)[0])
        waypoints.append(navigator.waypoint[0].copy())
        return action

    episode = record_episode(env, act, seed=derive_seed(config.seed, Stream.ROLLOUT, 0))
    render.navigation_png(
        env.scenario,
        png,
        navigator.map.occupied[0].reshape(navigator.graph.shape),
        navigator.graph.cell,
        episode.poses[:, :2],
        navigator.path[0],
        np.array(waypoints),
        collided=episode.outcome == "collision",
        title=title,
    )
    return episode


def draw_rollouts(
    episodes: list[Episode],
    scenario: str,
    png: str | Path,
    gif: str | Path | None = None,
    title: str | None = None,
) -> None:
    """Draw every episode's trajectory on one PNG (obstacles where the first episode ended); with
    ``gif``, also animate the first episode."""
    from sim import load_scenario

    sc = load_scenario(scenario)
    first = episodes[0]
    render.scenario_png(
        sc, png, [e.poses[:, :2] for e in episodes], first.obstacle_positions[-1], title
    )
    if gif is not None:
        render.episode_gif(sc, gif, first.poses, first.obstacle_positions, first.ranges)
