"""The evaluation protocol: counts add up, only each world's first episode counts, repeats differ
by seed only, and the Wilson interval matches published values."""

import numpy as np
import pytest
from statsmodels.stats.proportion import proportion_confint
from test_agent_train import Corridor, tiny_config

import sim
from agent.config import TrainConfig, resolve_config
from agent.evaluate import eval_env_config, evaluate, wilson_interval


def test_wilson_interval_known_values():
    low, high = wilson_interval(8, 10)
    assert (round(low, 4), round(high, 4)) == (0.4902, 0.9433)
    for k, n in [(0, 20), (20, 20), (513, 1000), (999, 1000)]:
        np.testing.assert_allclose(
            wilson_interval(k, n), proportion_confint(k, n, method="wilson"), rtol=1e-9, atol=1e-12
        )
    assert wilson_interval(0, 1000)[0] == 0.0 and wilson_interval(1000, 1000)[1] == 1.0


def constant(action):
    return lambda obs, env: np.full(len(obs), action)


@pytest.mark.parametrize(
    "action, outcome, steps", [(0, "collision", {2}), (1, "timeout", {10}), (2, "success", {7, 8})]
)
def test_scripted_policies_give_hand_computed_outcomes(action, outcome, steps):
    # from x = 0.2 moving 0.1 per step (noise 0.01): the wall (x < 0.05) after 2 steps, the goal
    # (x >= 0.9) after 7 or 8, standing still times out at max_steps = 10
    res = evaluate(constant(action), tiny_config(**{"env.max_steps": 10}), make_env=Corridor)
    assert res.repeats.episodes.tolist() == [50, 50]
    assert (res.episodes.outcome == outcome).all()
    assert set(res.episodes.steps) == steps
    if outcome == "success":
        np.testing.assert_allclose(res.episodes.path_length, 0.75, atol=0.06)


def test_counts_add_up_and_repeats_differ_by_seed():
    rng = np.random.default_rng(0)

    def random_policy(obs, env):
        return rng.choice(3, size=len(obs), p=[0.3, 0.2, 0.5])

    config = tiny_config(**{"eval.episodes": 200, "eval.repeats": 3})
    res = evaluate(random_policy, config, make_env=Corridor)
    rep, ep = res.repeats, res.episodes
    assert (rep.successes + rep.collisions + rep.timeouts == rep.episodes).all()
    assert len(ep) == 600 and ep.groupby("repeat").episode.nunique().eq(200).all()
    for r in rep.itertuples():
        counts = ep[ep.repeat == r.repeat].outcome.value_counts()
        assert (counts.get("success", 0), counts.get("collision", 0), counts.get("timeout", 0)) == (
            r.successes,
            r.collisions,
            r.timeouts,
        )
        assert r.success_rate == pytest.approx(100 * r.successes / r.episodes)
        low, high = wilson_interval(r.successes, r.episodes)
        assert (r.wilson_low, r.wilson_high) == pytest.approx((100 * low, 100 * high))
    assert 0 < rep.successes.min() and rep.collisions.min() > 0
    # the repeats' worlds differ (own seeds): the path lengths are not the same episodes again
    paths = [ep[ep.repeat == r].path_length.to_numpy() for r in range(3)]
    assert not np.array_equal(paths[0], paths[1]) and not np.array_equal(paths[1], paths[2])


def test_evaluation_is_a_function_of_the_seed():
    a = evaluate(constant(2), tiny_config(seed=4), make_env=Corridor)
    b = evaluate(constant(2), tiny_config(seed=4), make_env=Corridor)
    c = evaluate(constant(2), tiny_config(seed=5), make_env=Corridor)
    assert a.episodes.equals(b.episodes)
    assert not a.episodes.path_length.equals(c.episodes.path_length)


def test_evaluation_starts_are_jittered_within_the_configured_disc_and_angle():
    config = resolve_config({}, {"eval.start_jitter": 0.05, "eval.heading_jitter": 0.1})
    env_config = eval_env_config(config)
    assert env_config.lidar.noise_std == config.eval.lidar_noise and not env_config.random_start
    env = sim.BatchedNavEnv("E1-1", num_envs=500, config=env_config, seed=0)
    env.reset()
    start = env.scenario.start
    pose = env.robot_pose
    offset = np.hypot(pose[:, 0] - start[0], pose[:, 1] - start[1])
    turn = (pose[:, 2] - start[2] + np.pi) % (2 * np.pi) - np.pi
    assert offset.max() <= 0.05 and offset.max() > 0.04 and offset.min() < 0.01
    assert np.abs(turn).max() <= 0.1 + 1e-12 and np.abs(turn).max() > 0.09
    # no jitter: every start is the scenario's
    plain = sim.BatchedNavEnv("E1-1", num_envs=3, config=TrainConfig().env.model_copy(
        update={"random_start": False}), seed=0)
    plain.reset()
    np.testing.assert_array_equal(plain.robot_pose, np.tile(start, (3, 1)))


def test_a_kept_world_steps_on_exactly_as_it_would_have():
    config = eval_env_config(TrainConfig())
    full = sim.BatchedNavEnv("E2-4", num_envs=6, config=config, seed=3)
    kept = sim.BatchedNavEnv("E2-4", num_envs=6, config=config, seed=3)
    full.reset(), kept.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        actions = rng.integers(0, 10, 6)
        full.step(actions), kept.step(actions)
    rows = np.array([4, 1, 5])
    kept.keep(rows)
    assert kept.num_envs == 3 and kept.robot_pose.shape == (3, 3)
    for _ in range(30):  # some worlds end and begin new episodes on the way
        actions = rng.integers(0, 10, 6)
        a, b = full.step(actions), kept.step(actions[rows])
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x[rows], y)
        np.testing.assert_array_equal(full.robot_pose[rows], kept.robot_pose)
        np.testing.assert_array_equal(full.obstacle_positions[rows], kept.obstacle_positions)


def counted_keeps(monkeypatch) -> list[int]:
    """The sizes ``BatchedNavEnv.keep`` is called with from now on."""
    kept: list[int] = []
    keep = sim.BatchedNavEnv.keep

    def counting(env, rows):
        kept.append(len(rows))
        keep(env, rows)

    monkeypatch.setattr(sim.BatchedNavEnv, "keep", counting)
    return kept


@pytest.mark.parametrize("planner", ["none", "map"])
def test_dropping_ended_worlds_changes_no_result_bit_for_bit(planner, monkeypatch):
    import torch

    from agent import evaluate as ev
    from agent.network import QNetwork
    from agent.shield import Shield
    from nav import NavConfig, navigated

    config = resolve_config({}, {"eval.lidar_noise": 0.01, "env.max_steps": 150})
    env_config = eval_env_config(config)
    torch.manual_seed(3)  # an untrained net: successes, collisions and timeouts of many lengths
    net = QNetwork(env_config.lidar.n_beams + 3, len(env_config.action_table()))
    local = ev.greedy_policy(net, Shield(env_config, 1.0, beams=90, foresight=True))

    def run(share):
        kept = counted_keeps(monkeypatch)
        monkeypatch.setattr(ev, "COMPACT_SHARE", share)
        env = sim.BatchedNavEnv("test", num_envs=40, config=env_config, seed=9)
        policy = navigated(local, NavConfig(planner=planner), first_episode_only=True)(env)
        return ev.run_episodes(policy, env, 40, env_config.max_steps), kept

    compacted, kept = run(ev.COMPACT_SHARE)
    stepped_to_the_end, never = run(2.0)
    assert len(kept) >= 2 and not never  # the worlds were dropped in steps, or not at all
    assert np.bincount(compacted["outcome"], minlength=3).min() >= 3
    for key, value in stepped_to_the_end.items():
        np.testing.assert_array_equal(compacted[key], value, err_msg=key)


def test_a_policy_that_cannot_follow_is_stepped_over_every_world(monkeypatch):
    from agent.evaluate import run_episodes

    kept = counted_keeps(monkeypatch)
    env = sim.BatchedNavEnv("test", num_envs=20, config=eval_env_config(TrainConfig()))
    rng = np.random.default_rng(1)
    res = run_episodes(lambda obs, env: rng.integers(0, 10, len(obs)), env, 20, 200)
    assert not kept and env.num_envs == 20 and len(set(res["steps"])) > 1


def test_the_barn_score_by_hand():
    """t_opt = 2.2 m / 0.22 m/s = 10 s; the time is clipped to [20, 80] s."""
    from agent.evaluate import barn_score

    got = barn_score(np.array([True, True, True, True, False]), np.full(5, 2.2),
                     np.array([15.0, 50.0, 100.0, 20.0, 30.0]), 0.22)
    np.testing.assert_allclose(got, [0.5, 0.2, 0.125, 0.5, 0.0])


def test_episodes_cycle_over_a_scenarios_pairs_and_say_which(tmp_path):
    import yaml

    from agent.baselines import Oracle
    from agent.config import TrainConfig

    (tmp_path / "pairs.yaml").write_text(yaml.safe_dump({
        "arena": {"width": 4.0, "height": 3.0, "origin": [-1.0, 2.0]},
        "pairs": [{"start": [-0.5, 2.5], "goal": [2.5, 4.5]},
                  {"start": [2.5, 2.5], "goal": [-0.5, 4.5]},
                  {"start": [1.0, 3.5, 0.0], "goal": [2.0, 3.5]}],
        "static": [{"type": "circle", "center": [1.0, 4.2], "radius": 0.3}],
    }))
    config = TrainConfig().model_copy(update={"eval": TrainConfig().eval.model_copy(
        update={"episodes": 9, "repeats": 1})})
    res = evaluate(Oracle(config.env), config, str(tmp_path / "pairs.yaml"))
    assert res.episodes.pair.tolist() == [0, 1, 2] * 3
    assert (res.episodes.outcome == "success").all()
    short = res.episodes.groupby("pair").spl.mean()
    assert (short > 0.5).all()
