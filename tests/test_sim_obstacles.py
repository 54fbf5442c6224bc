"""Moving obstacles: exact positions of the bounce and patrol motions, and the per-episode draws."""

import numpy as np

from sim.scenario import parse_scenario


def _moving(*specs):
    return parse_scenario(
        {
            "arena": {"width": 6.0, "height": 6.0},
            "start": [5.5, 5.5],
            "goal": [5.5, 4.5],
            "moving": list(specs),
        }
    ).moving


def test_bounce_reflects_off_the_region_sides():
    # the centre stays in [1.0, 2.0] x [1.0, 3.0] (region of the disc shrunk by the radius 0.5)
    mov = _moving(
        {
            "type": "bounce",
            "radius": 0.5,
            "speed": 0.5,
            "region": {"min": [0.5, 0.5], "max": [2.5, 3.5]},
        }
    )
    params = np.array([1.2, 1.5, 0.3, -0.4]).reshape(4, 1, 1)
    pos, vel = mov.at(params, np.array([3.0]))
    # x: 1.2 + 0.9 = 2.1 -> reflected at 2.0 to 1.9; y: 1.5 - 1.2 = 0.3 -> reflected at 1.0 to 1.7
    np.testing.assert_allclose(pos[:, 0, 0], [1.9, 1.7])
    np.testing.assert_allclose(vel[:, 0, 0], [-0.3, 0.4])
    pos, vel = mov.at(
        params, np.array([8.0])
    )  # x: 1.2 + 2.4 = 3.6 -> 2.0 - 1.6 -> reflected again: 1.6
    np.testing.assert_allclose(pos[0, 0, 0], 1.6)
    np.testing.assert_allclose(vel[0, 0, 0], 0.3)


def test_patrol_runs_around_its_loop():
    square = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]
    mov = _moving(
        {"type": "patrol", "radius": 0.1, "speed": 0.5, "waypoints": square},
        {"type": "patrol", "radius": 0.1, "speed": 0.5, "waypoints": [[1.0, 4.0], [3.0, 4.0]]},
    )
    np.testing.assert_allclose(mov.loop_length, [4.0, 4.0])
    params = np.zeros((4, 2, 3))
    params[0] = [
        [0.5, 0.5, 0.5],
        [0.0, 0.0, 0.0],
    ]  # start 0.5 m along the loop / at the first point
    params[1] = 0.5  # speed
    pos, vel = mov.at(params, np.array([0.0, 2.0, 7.5]))
    # square: s = 0.5 -> (1.5, 1); s = 1.5 -> (2, 1.5); s = 4.25 = 0.25 -> (1.25, 1)
    np.testing.assert_allclose(pos[:, 0].T, [[1.5, 1.0], [2.0, 1.5], [1.25, 1.0]])
    np.testing.assert_allclose(vel[:, 0].T, [[0.5, 0.0], [0.0, 0.5], [0.5, 0.0]])
    # back and forth: s = 0 -> (1, 4); s = 1 -> (2, 4) going out; s = 3.75 -> (1.25, 4) coming back
    np.testing.assert_allclose(pos[:, 1].T, [[1.0, 4.0], [2.0, 4.0], [1.25, 4.0]])
    np.testing.assert_allclose(vel[:, 1].T, [[0.5, 0.0], [0.5, 0.0], [-0.5, 0.0]])


def test_draws_stay_in_their_ranges():
    mov = _moving(
        {
            "type": "bounce",
            "radius": 0.2,
            "speed": [0.03, 0.08],
            "region": {"min": [1.0, 1.0], "max": [3.0, 2.0]},
            "heading": [0.0, 0.5],
        },
        {
            "type": "patrol",
            "radius": 0.1,
            "speed": [0.05, 0.1],
            "waypoints": [[1.0, 4.0], [3.0, 4.0]],
            "phase": [0.25, 0.5],
        },
    )
    params = mov.draw(np.random.default_rng(3).random((4, mov.count, 500)))
    x0, y0, vx, vy = params[:, 0]
    assert ((x0 >= 1.2) & (x0 <= 2.8) & (y0 >= 1.2) & (y0 <= 1.8)).all()
    speed, heading = np.hypot(vx, vy), np.arctan2(vy, vx)
    assert ((speed >= 0.03 - 1e-12) & (speed <= 0.08 + 1e-12)).all()
    assert ((heading >= 0.0) & (heading <= 0.5 + 1e-12)).all()
    s0, v = params[0, 1], params[1, 1]
    assert ((s0 >= 1.0) & (s0 <= 2.0)).all() and ((v >= 0.05) & (v <= 0.1)).all()
    assert np.ptp(s0) > 0.5 and np.ptp(speed) > 0.03  # really drawn, not constant
