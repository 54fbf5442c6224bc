"""Per-world random streams: a world behaves the same whatever worlds are stepped beside it."""

import math

import numpy as np
import pytest
from scipy import stats

import sim
from sim import streams
from sim.config import EnvConfig, RewardConfig
from sim.scenario import parse_scenario

NOISY = EnvConfig(lidar={"noise_std": 0.02})  # random starts, LiDAR noise, moving obstacles
MINE = RewardConfig(a1=0.3, a2=5.0, a3=0.1, a4=1.2, a5=0.4, collision_penalty=-80.0)


def _trajectory(env, block, actions, mate_seed=0):
    """Step ``env`` with ``actions`` (T, n) in the worlds of ``block`` (a slice) and random
    actions elsewhere; return everything the block's worlds returned."""
    mates = np.random.default_rng(mate_seed)
    obs, _ = env.reset()
    out = [obs[block]]
    for a in actions:
        full = mates.integers(0, env.single_action_space.n, env.num_envs)
        full[block] = a
        obs, reward, terminated, truncated, info = env.step(full)
        out += [obs[block], reward[block], terminated[block], truncated[block]]
        out += [info["final_obs"][block], info["reward_parts"][block], info["collision"][block]]
    return out


@pytest.mark.parametrize("pack, position", [(2, 1), (8, 5)])
def test_a_world_block_is_the_same_alone_and_in_a_pack_with_any_mates(pack, position):
    n, seed = 6, 1234
    actions = np.random.default_rng(0).integers(0, 10, (120, n))
    alone = _trajectory(sim.BatchedNavEnv("train", n, NOISY, MINE, seed=seed), slice(None), actions)
    seeds = [int(s) for s in np.random.default_rng(pack).integers(0, 2**31, pack)]
    seeds[position] = seed
    rewards = [RewardConfig(a1=0.01 * k, a3=0.5, collision_penalty=-k) for k in range(pack)]
    rewards[position] = MINE
    packed = sim.BatchedNavEnv("train", n * pack, NOISY, rewards, seed=seeds)
    block = slice(position * n, (position + 1) * n)
    together = _trajectory(packed, block, actions, mate_seed=pack)
    assert sum(x.sum() for x in alone[3::7]) >= 3  # episodes ended: resets were compared too
    for x, y in zip(alone, together, strict=True):
        np.testing.assert_array_equal(x, y)


def test_a_blocks_state_resumes_in_another_pack():
    env = sim.BatchedNavEnv("test", 8, NOISY, seed=[5, 6])
    env.reset()
    actions = np.random.default_rng(1).integers(0, 10, (40, 8))
    for a in actions[:20]:
        env.step(a)
    state = env.get_state(slice(4, 8))  # the block seeded 6
    expected = [env.step(a)[0][4:] for a in actions[20:]]
    other = sim.BatchedNavEnv("test", 12, NOISY, seed=[1, 2, 3])
    other.reset()
    other.set_state(state, slice(0, 4))
    for a, obs in zip(actions[20:], expected):
        np.testing.assert_array_equal(other.step(np.r_[a[4:], a[4:], a[4:]])[0][:4], obs)


def test_draws_are_uniform_and_normal_and_keys_are_distinct():
    keys = streams.world_keys([0, 1], 20_000)
    assert len(np.unique(keys)) == len(keys)
    np.testing.assert_array_equal(keys[10_000:], streams.world_keys(1, 10_000))
    root = streams.counters(keys, np.arange(len(keys)), streams.NOISE, 3)
    u = streams.uniform(root, 4)
    assert u.min() >= 0 and u.max() < 1
    assert stats.kstest(u.ravel(), "uniform").pvalue > 1e-3
    assert abs(np.corrcoef(u[0], u[1])[0, 1]) < 0.02  # slots of one draw are independent
    z = streams.normal(root, 3).ravel()
    assert z.dtype == np.float32 and stats.kstest(z, "norm").pvalue > 1e-3
    # another episode or counter gives other numbers
    assert not np.array_equal(u, streams.uniform(streams.counters(keys, 0, streams.NOISE, 3), 4))
    assert not np.array_equal(u, streams.uniform(streams.counters(keys, 0, streams.NOISE, 4), 4))


def _splitmix64_slot(root: int, j: int) -> int:
    """Slot ``j`` of a draw rooted at ``root``, in Python integers (SplitMix64's finalizer)."""
    mask = 2**64 - 1
    z = root ^ (((j + 1) * 0x9E3779B97F4A7C15) & mask)
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return z ^ (z >> 31)


def test_draws_are_splitmix64_slots_and_box_muller_of_their_halves():
    root = streams.counters(streams.world_keys(3, 5), np.arange(5), streams.DENSE_NOISE, 7)
    u, z = streams.uniform(root, 4), streams.normal(root, 4)
    for i, r in enumerate(root):
        for j in range(4):
            bits = _splitmix64_slot(int(r), j)
            assert u[j, i] == (bits >> 11) * 2.0**-53
            u1, u2 = ((bits >> 32) + 0.5) * 2.0**-32, (bits & 0xFFFFFFFF) * 2.0**-32
            expected = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
            assert z[j, i] == pytest.approx(expected, rel=1e-6, abs=1e-7)


def _jitter_room():
    """A 3 x 2 m room, start (1.0, 1.0) heading 0.5; a box 0.25 m east of the start and a disc
    patrolling 0.3 m north of it, both inside the jitter disc of 0.4 m."""
    return parse_scenario(
        {
            "arena": {"width": 3.0, "height": 2.0},
            "start": [1.0, 1.0],
            "start_heading": 0.5,
            "goal": [2.7, 1.7],
            "static": [{"type": "rect", "min": [1.25, 0.6], "max": [1.6, 1.4]}],
            "moving": [
                {
                    "type": "patrol",
                    "radius": 0.08,
                    "speed": [0.05, 0.1],
                    "phase": [0.0, 1.0],
                    "waypoints": [[0.6, 1.3], [1.1, 1.3]],
                }
            ],
        }
    )


def test_start_jitter_within_bounds_clear_of_obstacles_and_seeded():
    config = EnvConfig(random_start=False, start_jitter=0.4, heading_jitter=0.3)
    env = sim.BatchedNavEnv(_jitter_room(), 4000, config, seed=3)
    env.reset()
    pose, sc = env.robot_pose, env.scenario
    offset = np.hypot(pose[:, 0] - 1.0, pose[:, 1] - 1.0)
    assert offset.max() <= 0.4 and offset.max() > 0.38
    turn = pose[:, 2] - 0.5
    assert np.abs(turn).max() <= 0.3 and np.abs(turn).max() > 0.29
    assert abs(turn.mean()) < 0.02
    r, margin = config.robot.radius, config.start_clearance
    assert (sc.geometry.clearance(pose[:, 0], pose[:, 1]) >= r + margin).all()
    assert sc.is_reachable(pose[:, 0], pose[:, 1]).all()
    gap = np.hypot(*(env.obstacle_positions[:, 0] - pose[:, :2]).T)
    assert (gap >= r + margin + sc.moving.radii[0]).all()
    # uniform in the disc: in the south-west quarter no obstacle is near, and there a quarter of
    # the starts lie within half the radius
    sw = (pose[:, 0] < 1.0) & (pose[:, 1] < 1.0)
    assert sw.sum() > 800
    assert abs((offset[sw] <= 0.2).mean() - 0.25) < 0.05
    again = sim.BatchedNavEnv(_jitter_room(), 4000, config, seed=3)
    again.reset()
    np.testing.assert_array_equal(again.robot_pose, pose)
    other = sim.BatchedNavEnv(_jitter_room(), 4000, config, seed=4)
    other.reset()
    assert not np.array_equal(other.robot_pose, pose)


def test_no_jitter_starts_at_the_scenario_start_and_random_start_ignores_jitter():
    still = sim.BatchedNavEnv(_jitter_room(), 50, EnvConfig(random_start=False), seed=1)
    still.reset()
    np.testing.assert_array_equal(still.robot_pose, np.tile([1.0, 1.0, 0.5], (50, 1)))
    turned = EnvConfig(random_start=False, heading_jitter=0.2)
    env = sim.BatchedNavEnv(_jitter_room(), 50, turned, seed=1)
    env.reset()
    np.testing.assert_array_equal(env.robot_pose[:, :2], np.tile([1.0, 1.0], (50, 1)))
    a = sim.BatchedNavEnv("train", 50, EnvConfig(start_jitter=0.3), seed=2)
    b = sim.BatchedNavEnv("train", 50, EnvConfig(), seed=2)
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])
