"""Scenario files: every shipped one loads and is solvable; every bad file gets its message."""

import textwrap

import numpy as np
import pytest

import sim
from nav.planner import free_space_cost
from navdoe.errors import InputError
from sim.geometry import StaticGeometry
from sim.obstacles import BOUNCE, PATROL
from sim.scenario import load_scenario, parse_scenario

NAMES = ["train", "test", "E1-1", "E1-2", "E1-3", "E1-4", "E2-1", "E2-2", "E2-3", "E2-4", "lab"]


def _crosses(a, b, p, q):
    """Whether segments ab and pq intersect (orientation test)."""

    def orient(u, v, w):
        return np.sign((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))

    return orient(a, b, p) != orient(a, b, q) and orient(p, q, a) != orient(p, q, b)


def test_every_shipped_scenario_loads_and_its_goal_is_reachable():
    assert sim.list_scenarios() == NAMES
    for name in NAMES:
        sc = load_scenario(name)
        assert sc.is_reachable(np.array([sc.start[0]]), np.array([sc.start[1]]))[0], name
        assert sc.is_reachable(np.array([sc.goal[0]]), np.array([sc.goal[1]]))[0], name
        assert sc.geometry.clearance(sc.start[0], sc.start[1]) >= sc.robot_radius


def test_scenarios_are_built_as_specified():
    train, test = load_scenario("train"), load_scenario("test")
    for sc, moving in ((train, 7), (test, 6)):
        assert (sc.width, sc.height) == (5.0, 3.0)
        assert tuple(sc.start[:2]) == (0.5, 0.5) and tuple(sc.goal) == (4.5, 2.5)
        assert len(sc.geometry.boxes) == 3 and sc.moving.count == moving
        assert ((sc.moving.radii >= 0.10) & (sc.moving.radii <= 0.15)).all()
        assert sc.moving.speed_range.max() >= 0.08 and sc.moving.speed_range.min() >= 0.03
    assert not np.allclose(train.geometry.boxes, test.geometry.boxes)
    # every moving obstacle of `test` crosses the straight line start -> goal
    s, g = test.start[:2], test.goal
    for i in range(test.moving.count):
        if test.moving.kinds[i] == PATROL:
            loop = np.vstack([test.moving.waypoints[i], test.moving.waypoints[i][:1]])
            assert any(_crosses(s, g, a, b) for a, b in zip(loop[:-1], loop[1:], strict=True)), i
        else:
            x0, y0, x1, y1 = test.moving.region[i]
            corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
            assert any(
                _crosses(s, g, a, b) for a, b in zip(corners[:-1], corners[1:], strict=True)
            ), i
    for name in ("E1-1", "E1-2", "E1-3", "E1-4"):
        assert len(load_scenario(name).geometry.boxes) == 10
    assert tuple(load_scenario("E1-4").goal) == (1.5, 2.0)
    lab = load_scenario("lab")
    assert (lab.width, lab.height) == (2.5, 2.0)


def test_maze_e1_closes_one_passage_after_another():
    passage = {"A": (2.475, 0.25), "B": (2.475, 1.5), "C": (2.475, 2.7)}

    def open_passages(name):
        sc = load_scenario(name)
        return {
            k for k, (x, y) in passage.items() if sc.is_reachable(np.array([x]), np.array([y]))[0]
        }

    assert open_passages("E1-1") == {"A", "B", "C"}
    assert open_passages("E1-2") == {"A", "C"}
    assert open_passages("E1-3") == {"A"}
    e1, e2 = load_scenario("E1-1").geometry.boxes, load_scenario("E1-2").geometry.boxes
    changed = np.flatnonzero((e1 != e2).any(axis=1))
    assert len(changed) == 1 and e2[changed[0], 3] > e1[changed[0], 3]  # one block lengthened


@pytest.mark.parametrize("name", NAMES)
def test_every_route_leaves_the_robot_room_to_pass(name):
    """A disc of 0.16 m radius (the robot's 0.105 m plus 5.5 cm a side) reaches every goal."""
    sc = load_scenario(name)
    graph, free = free_space_cost(sc, 0.16, 0.02)
    dist, _ = graph.search(free[None], [graph.cells(sc.goal[0], sc.goal[1])])
    assert np.isfinite(dist[0, graph.cells(sc.start[0], sc.start[1])])


GOOD = {
    "arena": {"width": 3.0, "height": 2.0},
    "start": [0.4, 0.4],
    "goal": [2.6, 1.6],
    "static": [{"type": "rect", "min": [1.2, 0.0], "max": [1.5, 1.2]}],
    "moving": [
        {
            "type": "patrol",
            "radius": 0.1,
            "speed": [0.05, 0.08],
            "waypoints": [[2.2, 0.3], [2.2, 1.7]],
        }
    ],
}


@pytest.mark.parametrize(
    "data, key, words",
    [
        ({k: v for k, v in GOOD.items() if k != "arena"}, "arena", "missing"),
        ({**GOOD, "static": [{"type": "star", "min": [1, 1]}]}, "static[0].type", "rect"),
        ({**GOOD, "static": [{"min": [1, 1], "max": [2, 2]}]}, "static[0].type", "shape type"),
        (
            {**GOOD, "static": [{"type": "rect", "min": [1.5, 0.0], "max": [1.2, 1.2]}]},
            "static[0].max",
            "above and right",
        ),
        (
            {**GOOD, "static": [{"type": "rect", "min": [1.2, 0.0], "max": [1.5]}]},
            "static[0].max[1]",
            "missing",
        ),
        (
            {**GOOD, "static": [{"type": "polygon", "points": [[1, 1], [2, 1]]}]},
            "static[0].points",
            "at least 3",
        ),
        (
            {**GOOD, "static": [{"type": "polygon", "points": [[1, 1], [2, 1], [3, 1]]}]},
            "static[0].points",
            "area",
        ),
        (
            {**GOOD, "static": [{"type": "rect", "min": [1.2, 0.0], "max": [3.5, 1.2]}]},
            "static[0]",
            "inside the arena",
        ),
        (
            {
                **GOOD,
                "static": [{"type": "rect", "min": [1.2, 0.0], "max": [1.5, 1.2], "colour": "red"}],
            },
            "static[0].colour",
            "Extra inputs",
        ),
        ({**GOOD, "arena": {"width": "wide", "height": 2.0}}, "arena.width", "number"),
        ({**GOOD, "start": [3.5, 0.4]}, "start", "inside the arena"),
        ({**GOOD, "goal": [2.6, -1.0]}, "goal", "inside the arena"),
        ({**GOOD, "start": [1.3, 0.5]}, "start", "robot's disc"),
        ({**GOOD, "start": [1.1, 0.5]}, "start", "robot's disc"),
        ({**GOOD, "goal": [1.3, 0.5]}, "goal", "inside static[0]"),
        (
            {**GOOD, "static": [{"type": "rect", "min": [1.2, 0.0], "max": [1.5, 2.0]}]},
            "goal",
            "can reach",
        ),
        (
            {**GOOD, "static": [{"type": "rect", "min": [1.2, 0.0], "max": [1.5, 1.85]}]},
            "goal",
            "can reach",
        ),
        (
            {
                **GOOD,
                "moving": [
                    {
                        "type": "bounce",
                        "radius": 0.2,
                        "speed": 0.05,
                        "region": {"min": [2, 1], "max": [2.3, 1.5]},
                    }
                ],
            },
            "moving[0].region",
            "wider and taller",
        ),
        (
            {
                **GOOD,
                "moving": [
                    {
                        "type": "patrol",
                        "radius": 0.1,
                        "speed": [0.08, 0.05],
                        "waypoints": [[2.2, 0.3], [2.2, 1.7]],
                    }
                ],
            },
            "moving[0].speed",
            "low <= high",
        ),
        (
            {
                **GOOD,
                "moving": [
                    {
                        "type": "patrol",
                        "radius": 0.1,
                        "speed": 0.05,
                        "waypoints": [[0.5, 0.3], [2.2, 0.3]],
                    }
                ],
            },
            "moving[0].waypoints",
            "off the static obstacles",
        ),
        (
            {
                **GOOD,
                "moving": [
                    {
                        "type": "patrol",
                        "radius": 0.1,
                        "speed": 0.05,
                        "waypoints": [[2.2, 0.3], [2.2, 0.3]],
                    }
                ],
            },
            "moving[0].waypoints",
            "distinct",
        ),
        (
            {**GOOD, "moving": [{"type": "patrol", "radius": 0.1, "speed": 0.05}]},
            "moving[0].waypoints",
            "missing",
        ),
    ],
)
def test_bad_scenarios_name_the_file_and_the_key(tmp_path, data, key, words):
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as err:
        load_scenario(path)
    assert err.value.source == str(path.resolve())
    assert err.value.key == key
    assert words in err.value.expected


def test_good_base_scenario_loads_and_bad_yaml_and_names_are_refused(tmp_path):
    sc = parse_scenario(GOOD, "good.yaml")
    assert sc.moving.count == 1 and sc.start[2] == pytest.approx(np.arctan2(1.2, 2.2))
    path = tmp_path / "broken.yaml"
    path.write_text("arena: {width: 3\n")
    with pytest.raises(InputError, match="broken.yaml: valid YAML"):
        load_scenario(path)
    with pytest.raises(InputError, match="scenario: nowhere: one of train, test"):
        load_scenario("nowhere")
    with pytest.raises(InputError, match="a mapping"):
        parse_scenario([1, 2], "list.yaml")


def test_a_file_scenario_with_polygons_and_walls(tmp_path):
    path = tmp_path / "room.yaml"
    path.write_text(
        textwrap.dedent("""
        name: room
        arena: {width: 3.0, height: 2.0}
        start: [0.3, 0.3]
        start_heading: 1.0
        goal: [2.7, 1.7]
        static:
          - {type: polygon, points: [[1.0, 0.8], [1.6, 0.8], [1.3, 1.3]]}
          - {type: wall, points: [[2.0, 0.0], [2.0, 1.2]]}
        moving:
          - {type: bounce, radius: 0.1, speed: 0.05, heading: [0.5, 0.5],
             region: {min: [0.0, 1.4], max: [0.9, 2.0]}}
    """)
    )
    sc = load_scenario(path)
    assert sc.name == "room" and sc.start[2] == 1.0
    assert len(sc.geometry.polygons) == 1 and len(sc.geometry.walls) == 1
    assert sc.geometry.clearance(1.3, 1.0) == 0.0  # inside the triangle
    assert sc.geometry.clearance(2.0, 0.5) == 0.0  # on the wall
    assert sc.geometry.clearance(2.1, 0.5) == pytest.approx(0.1)
    assert sc.moving.kinds[0] == BOUNCE
    np.testing.assert_allclose(sc.moving.region[0], [0.1, 1.5, 0.8, 1.9])


def test_clearance_against_sampled_boundaries_and_matplotlib_paths():
    """Random boxes, polygons and walls: the clearance is 0 exactly inside a box or a polygon
    (matplotlib's ``Path.contains_points``, simple polygons) or outside the arena, and elsewhere
    the distance to the nearest of 400 points sampled along each boundary segment (less their
    spacing)."""
    from matplotlib.path import Path as MplPath

    rng = np.random.default_rng(4)
    for _ in range(5):
        polygons = []  # simple (star-shaped) ones, where every rule for inside agrees
        for _ in range(2):
            angle = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 7)))
            radius = rng.uniform(0.1, 0.5, len(angle))
            centre = rng.uniform(0.6, 2.4, 2)
            polygons.append(centre + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1))
        walls = [rng.uniform(0.2, 2.8, (3, 2))]
        corner = rng.uniform(0.2, 2.2, (2, 2))
        boxes = np.hstack([corner, corner + rng.uniform(0.1, 0.6, (2, 2))])
        geometry = StaticGeometry([0.0, 0.0, 3.0, 3.0], boxes, polygons, walls)
        x, y = rng.uniform(-0.1, 3.1, 600), rng.uniform(-0.1, 3.1, 600)
        d = geometry.clearance(x, y)
        points = np.stack([x, y], axis=1)
        inside = np.zeros(len(x), dtype=bool)
        for p in polygons:
            inside |= MplPath(p).contains_points(points)
        for b in boxes:
            inside |= (b[0] <= x) & (x <= b[2]) & (b[1] <= y) & (y <= b[3])
        inside |= (x <= 0) | (x >= 3) | (y <= 0) | (y >= 3)
        assert (d[inside] == 0).all()
        samples, spacing = [], 0.0
        for seg in geometry.all_segments():
            t = np.linspace(0.0, 1.0, 400)[:, None]
            samples.append(seg[:2] + t * (seg[2:] - seg[:2]))
            spacing = max(spacing, np.hypot(*(seg[2:] - seg[:2])) / 399)
        nearest = np.hypot(*(points[:, None] - np.vstack(samples)[None]).transpose(2, 0, 1))
        ref = nearest.min(axis=1)[~inside]
        assert (d[~inside] <= ref + 1e-12).all() and (d[~inside] >= ref - spacing).all()
