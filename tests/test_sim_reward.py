"""Each partial reward against hand-computed numbers, directly and through the environment."""

import numpy as np
import pytest

import sim
from sim import reward
from sim.config import EnvConfig, LidarConfig, RewardConfig
from sim.scenario import parse_scenario


def _parts(d_prev, d, reached=False, rho_prev=(1.0,), rho=(1.0,), detect=3.5, scale=1.0):
    return reward.parts(
        np.array([d_prev]),
        np.array([d]),
        np.array([reached]),
        np.array([rho_prev]),
        np.array([rho]),
        detect,
        scale,
    )[0]


def test_goal_distance_and_progress_terms():
    # approaching: d 2.0 -> 1.6; retreating: 1.6 -> 2.0
    r = _parts(2.0, 1.6)
    assert r[0] == pytest.approx(1 / 1.6**2)
    assert r[1] == pytest.approx(0.4 / 2.0)
    assert r[4] == -1.0
    r = _parts(1.6, 2.0)
    assert r[1] == pytest.approx(-0.4 / 2.0)
    # goal reached: r2 = +100 whatever the progress
    assert _parts(0.25, 0.15, reached=True)[1] == 100.0


def test_obstacle_terms_count_only_beams_with_returns():
    rho_prev = (1.0, 2.0, 3.5, 0.5)
    rho = (0.8, 2.5, 3.5, 0.5)  # beam 2 sees nothing within the 3.5 m range
    r = _parts(1.0, 1.0, rho_prev=rho_prev, rho=rho)
    assert r[2] == pytest.approx(-(1 / 0.64 + 1 / 6.25 + 1 / 0.25), rel=1e-6)
    assert r[3] == pytest.approx((0.8 - 1.0) / 0.8 + (2.5 - 2.0) / 2.5, rel=1e-6)
    # a detection radius of 1 m keeps beams 0 and 3 only
    r = _parts(1.0, 1.0, rho_prev=rho_prev, rho=rho, detect=1.0)
    assert r[2] == pytest.approx(-(1 / 0.64 + 1 / 0.25), rel=1e-6)
    assert r[3] == pytest.approx((0.8 - 1.0) / 0.8, rel=1e-6)


def test_distance_scale_multiplies_every_distance():
    r = _parts(2.0, 1.6, rho_prev=(1.0, 2.0), rho=(0.8, 2.5), scale=100.0)
    assert r[0] == pytest.approx(1 / 160.0**2)
    assert r[1] == pytest.approx(0.4 / 2.0)  # a ratio of distances: unchanged
    assert r[2] == pytest.approx(-(1 / 80.0**2 + 1 / 250.0**2), rel=1e-6)
    assert r[3] == pytest.approx((0.8 - 1.0) / 0.8 + (2.5 - 2.0) / 2.5, rel=1e-6)


def test_total_is_weighted_sum_plus_collision_penalty():
    cfg = RewardConfig(a1=0.1, a2=2.0, a3=0.3, a4=4.0, a5=0.5, collision_penalty=-50.0)
    parts = np.array([[1.0, 2.0, 3.0, 4.0, -1.0], [0.5, 0.0, -1.0, 0.0, -1.0]])
    got = reward.total(parts, np.array([False, True]), cfg.weights(), cfg.collision_penalty)
    np.testing.assert_allclose(got, [0.1 + 4.0 + 0.9 + 16.0 - 0.5, 0.05 - 0.3 - 0.5 - 50.0])


def _box_room(range_max):
    """A 2 x 2 m room; the robot at (1, 0.5) faces east; four beams (east, north, west, south)."""
    scenario = parse_scenario(
        {
            "arena": {"width": 2.0, "height": 2.0},
            "start": [1.0, 0.5],
            "start_heading": 0.0,
            "goal": [1.0, 1.7],
        }
    )
    config = EnvConfig(
        lidar=LidarConfig(n_beams=4, range_max=range_max),
        linear_speeds=[0.15],
        angular_rates=[0.0],
        dt=0.5,
        random_start=False,
    )
    return sim.NavEnv(scenario, config=config, reward=RewardConfig(detection_radius=None))


def test_reward_parts_in_a_constructed_world():
    env = _box_room(range_max=3.5)
    env.reset(seed=0)
    _, total, _, _, info = env.step(0)  # 0.075 m east
    rho_prev = np.array([1.0, 1.5, 1.0, 0.5])
    rho = np.array([0.925, 1.5, 1.075, 0.5])
    d_prev, d = 1.2, np.hypot(0.075, 1.2)
    expected = [
        1 / d**2,
        (d_prev - d) / d,
        -(1 / rho**2).sum(),
        ((rho - rho_prev) / rho).sum(),
        -1.0,
    ]
    np.testing.assert_allclose(info["reward_parts"], expected, rtol=1e-5)
    assert total == pytest.approx(np.dot(expected, RewardConfig().weights()), rel=1e-5)


def test_beyond_range_beams_contribute_nothing_in_the_world():
    env = _box_room(range_max=1.2)  # the north beam (1.5 m) has no return
    env.reset(seed=0)
    obs, _, _, _, info = env.step(0)
    assert obs[1] == 1.0
    rho = np.array([0.925, 1.075, 0.5])
    rho_prev = np.array([1.0, 1.0, 0.5])
    np.testing.assert_allclose(info["reward_parts"][2], -(1 / rho**2).sum(), rtol=1e-5)
    np.testing.assert_allclose(info["reward_parts"][3], ((rho - rho_prev) / rho).sum(), rtol=1e-5)
