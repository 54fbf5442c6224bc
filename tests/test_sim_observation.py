"""The observation layout, built from raw quantities as the robot node will, and LiDAR noise."""

import numpy as np

import sim
from sim import observation
from sim.config import EnvConfig
from sim.scenario import parse_scenario


def test_build_from_a_raw_scan():
    ranges = np.array([1.75, np.inf, np.nan, 0.05, 5.0, 3.5])
    obs = observation.build(
        ranges,
        goal_distance=3.0,
        goal_bearing=np.pi / 6,
        range_min=0.12,
        range_max=3.5,
        goal_distance_max=6.0,
    )
    assert obs.dtype == np.float32 and obs.shape == (9,)
    np.testing.assert_allclose(obs[:6], [0.5, 1.0, 1.0, 0.12 / 3.5, 1.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(obs[6:], [0.5, 0.5, np.sqrt(3) / 2], rtol=1e-6)
    far = observation.build(
        np.ones((2, 4)), np.array([7.0, 0.0]), np.array([np.pi, -np.pi / 2]), 0.12, 3.5, 6.0
    )
    np.testing.assert_allclose(far[:, 4:], [[1.0, 0.0, -1.0], [0.0, -1.0, 0.0]], atol=1e-7)


def test_env_observation_matches_one_built_by_hand():
    # a 2 x 2 m room, the robot at (1.0, 0.5) facing east, the goal at (1.0, 1.7), four beams
    # (east, north, west, south); a disc of radius 0.1 parked 0.6 m west of the robot
    scenario = parse_scenario(
        {
            "arena": {"width": 2.0, "height": 2.0},
            "start": [1.0, 0.5],
            "start_heading": 0.0,
            "goal": [1.0, 1.7],
            "moving": [
                {
                    "type": "patrol",
                    "radius": 0.1,
                    "speed": 0.0,
                    "phase": 0.0,
                    "waypoints": [[0.4, 0.5], [0.4, 0.6]],
                }
            ],
        }
    )
    config = EnvConfig(
        lidar={"n_beams": 4}, linear_speeds=[0.15], angular_rates=[0.0], random_start=False
    )
    env = sim.NavEnv(scenario, config=config)
    obs, _ = env.reset(seed=0)
    # ranges / 3.5; distance 1.2 / 6; the goal straight left of the robot: sin 1, cos 0
    expected = [1.0 / 3.5, 1.5 / 3.5, 0.5 / 3.5, 0.5 / 3.5, 0.2, 1.0, 0.0]
    np.testing.assert_allclose(obs, expected, rtol=1e-6, atol=1e-7)
    obs, *_ = env.step(0)  # 0.075 m east
    d, bearing = np.hypot(0.075, 1.2), np.arctan2(1.2, -0.075)
    ranges = [0.925, 1.5, 0.575, 0.5]
    expected = [*(np.array(ranges) / 3.5), d / 6.0, np.sin(bearing), np.cos(bearing)]
    np.testing.assert_allclose(obs, expected, rtol=1e-6, atol=1e-7)


def test_noise_on_beams_with_a_return_only():
    # same seed: the same obstacle draws at reset, then only the noise differs
    clean = sim.BatchedNavEnv("train", 200, seed=4)
    noisy = sim.BatchedNavEnv("train", 200, config=EnvConfig(lidar={"noise_std": 0.05}), seed=4)
    clean.reset()
    noisy.reset()
    a, b = clean.ranges.astype(float), noisy.ranges.astype(float)
    inside = (a > 0.5) & (a < 3.0)
    diff = (b - a)[inside]
    assert abs(diff.mean()) < 0.005 and 0.045 < diff.std() < 0.055
    np.testing.assert_array_equal(b[a == 3.5], 3.5)
