"""`doe scenario import`: a SLAM map or a Gazebo world becomes a scenario in its own frame;
every bad input is refused with exit 2 and one line, writing nothing."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from doe_cli import run
from PIL import Image

from sim import load_scenario
from sim.mapfile import cell_centre, read_map

DATA = Path(__file__).parent / "data"
TB3 = DATA / "maps" / "turtlebot3_world" / "map.yaml"
WORLD = DATA / "worlds" / "shapes.world"


def _write_map(folder: Path, pixels: np.ndarray, res: float, origin=(0.0, 0.0), **extra) -> Path:
    """A map_server map: ``pixels`` (rows from the top) as a PGM beside its YAML."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels.astype(np.uint8)).save(folder / "map.pgm")
    params = {"image": "map.pgm", "resolution": res, "origin": [origin[0], origin[1], 0.0],
              "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, **extra}
    (folder / "map.yaml").write_text(yaml.safe_dump(params))
    return folder / "map.yaml"


def test_the_turtlebot3_map_imports_in_its_frame_with_drawn_pairs(tmp_path):
    out = tmp_path / "out" / "tb3.yaml"
    code, text = run("scenario", "import", TB3, "--pairs", 20, "--seed", 4, "--out", out)
    assert code == 0, text
    assert {p.name for p in out.parent.iterdir()} == {"tb3.yaml", "tb3.png", "tb3.grid.png"}
    sc = load_scenario(out)
    assert sc.pair_count == 20 and sc.geometry.grid is not None
    # the map frame is kept: every cell the map knows occupied is an obstacle at the same (x, y),
    # every cell it knows free is clear
    m = read_map(TB3)
    h = m.state.shape[0]
    rows, cols = np.nonzero(m.state[::-1] == 1)  # rows from the top, as the image
    xy = np.array([cell_centre(m, r, c) for r, c in zip(rows, cols, strict=True)])
    x0, y0, x1, y1 = sc.bounds
    inside = (xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)
    assert inside.sum() > 700  # the walls' outer cells may lie beyond the cropped arena
    assert (sc.geometry.clearance(xy[inside, 0], xy[inside, 1]) == 0).all()
    free_r, free_c = np.nonzero(m.state[::-1] == 0)
    fxy = np.array([cell_centre(m, r, c) for r, c in zip(free_r, free_c, strict=True)])
    assert (sc.geometry.clearance(fxy[:, 0], fxy[:, 1]) > 0).mean() > 0.999
    assert h == 384
    starts, goals = sc.starts[:, :2], sc.goals
    assert (np.hypot(*(starts - goals).T) >= 2.0).all()
    assert sc.is_reachable(starts[:, 0], starts[:, 1], np.arange(20)).all()


def test_a_map_drawn_from_a_scenario_imports_back_to_the_same_obstacles(tmp_path):
    """E1-1 rasterised at 0.05 m in a map frame offset from the arena: the import's occupied
    cells are the cells whose centre lies in an obstacle, and its clearance is the scenario's
    within one cell."""
    original = load_scenario("E1-1")
    res, shift = 0.05, np.array([-3.2, 7.45])
    h, w = int(round(original.height / res)) + 2, int(round(original.width / res)) + 2
    cy = (np.arange(h) - 1 + 0.5) * res
    cx = (np.arange(w) - 1 + 0.5) * res
    solid = original.geometry.clearance(cx[None, :], cy[:, None]) == 0  # walls: outside arena
    pixels = np.where(solid, 0, 254)[::-1]
    path = _write_map(tmp_path / "e11", pixels, res, origin=tuple(float(v) for v in shift - res))
    start = original.start[:2] + shift
    goal = original.goal + shift
    out = tmp_path / "e11.yaml"
    code, text = run("scenario", "import", path, "--start", f"{start[0]},{start[1]}", "--goal",
                     f"{goal[0]},{goal[1]}", "--out", out)
    assert code == 0, text
    imported = load_scenario(out)
    grid = imported.geometry.grid
    assert grid is not None
    np.testing.assert_allclose(grid.origin, shift - res, atol=1e-9)
    np.testing.assert_array_equal(grid.occupied, solid)
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0, 5, 2000), rng.uniform(0, 3, 2000)])
    a = original.geometry.clearance(p[:, 0], p[:, 1])
    b = imported.geometry.clearance(p[:, 0] + shift[0], p[:, 1] + shift[1])
    near = a < 0.4
    assert np.abs(a[near] - b[near]).max() <= res * math.sqrt(2) / 2 + 1e-9
    np.testing.assert_allclose(imported.start[:2], start)


def test_a_gazebo_world_imports_to_rects_polygons_and_circles(tmp_path):
    out = tmp_path / "w.yaml"
    code, text = run("scenario", "import", WORLD, "--models", DATA / "worlds" / "models",
                     "--pairs", 5, "--min-distance", 1.0, "--margin", 0.5, "--out", out)
    assert code == 0, text
    assert "warning" in text  # the mesh and the non-static model are named
    data = yaml.safe_load(out.read_text())
    kinds = {s["type"] for s in data["static"]}
    assert "circle" in kinds and kinds <= {"rect", "polygon", "circle"}
    sc = load_scenario(out)
    assert sc.pair_count == 5 and len(sc.geometry.circles) >= 1


def _refused(tmp_path: Path, *args: object, words: str) -> None:
    out = tmp_path / "refused"
    out.mkdir(exist_ok=True)
    code, text = run("scenario", "import", *args, "--out", out / "s.yaml")
    assert code == 2, text
    assert words in text and "\n" not in text.strip(), text
    assert not list(out.iterdir()), "nothing is written"


def test_bad_maps_are_refused_naming_the_file_and_the_key(tmp_path):
    good = _write_map(tmp_path / "m", np.full((20, 20), 254), 0.05)
    missing = yaml.safe_load(good.read_text()) | {"image": "nowhere.pgm"}
    (tmp_path / "m" / "missing.yaml").write_text(yaml.safe_dump(missing))
    _refused(tmp_path, tmp_path / "m" / "missing.yaml", "--pairs", 1, words="image")
    no_res = {k: v for k, v in yaml.safe_load(good.read_text()).items() if k != "resolution"}
    (tmp_path / "m" / "nores.yaml").write_text(yaml.safe_dump(no_res))
    _refused(tmp_path, tmp_path / "m" / "nores.yaml", "--pairs", 1, words="resolution")
    (tmp_path / "m" / "text.pgm").write_text("not an image")
    (tmp_path / "m" / "text.yaml").write_text(yaml.safe_dump(
        yaml.safe_load(good.read_text()) | {"image": "text.pgm"}))
    _refused(tmp_path, tmp_path / "m" / "text.yaml", "--pairs", 1, words="image")


def test_bad_starts_goals_and_worlds_are_refused(tmp_path):
    # a pillar of the TurtleBot3 world: its centre is unknown or occupied
    _refused(tmp_path, TB3, "--start", "0,0", "--goal", "1.6,0.5", words="--start")
    # outside the hexagon, in the map's unknown space but inside the cropped arena
    _refused(tmp_path, TB3, "--start", "-1.5,-0.5", "--goal", "-2.75,2.45", words="unknown")
    # a closed room: no route for the robot's disc
    pixels = np.full((60, 60), 254)
    pixels[[0, -1], :] = pixels[:, [0, -1]] = 0
    pixels[10:30, 30] = pixels[10:30, 50] = pixels[10, 30:51] = pixels[30, 30:51] = 0
    closed = _write_map(tmp_path / "closed", pixels, 0.05)
    _refused(tmp_path, closed, "--start", "0.5,0.5", "--goal", "2.0,2.0", words="reach")
    # a Gazebo world without static geometry
    empty = tmp_path / "empty.world"
    shutil.copy(WORLD, empty)
    empty.write_text('<sdf version="1.6"><world name="w"><include><uri>model://ground_plane'
                     "</uri></include></world></sdf>")
    _refused(tmp_path, empty, "--pairs", 2, words="static boxes or cylinders")
    _refused(tmp_path, TB3, "--start", "1", "--goal", "1,1", words="X,Y")
    _refused(tmp_path, TB3, "--pairs", 3, "--min-distance", 40, words="pairs")
    _refused(tmp_path, TB3, words="--start")
    _refused(tmp_path, tmp_path / "nothing.txt", "--pairs", 1, words="map_server")


EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "worlds"


@pytest.mark.parametrize("world", ["pillar_field", "pillar_forest", "warehouse", "office"])
def test_the_example_worlds_import_to_their_committed_scenarios(tmp_path, world):
    """examples/worlds/ is what `doe scenario import` makes of its .world files (the same pairs
    from the same seed), and the study that probes them names files that load."""
    out = tmp_path / f"{world}.yaml"
    code, text = run("scenario", "import", EXAMPLES / f"{world}.world", "--pairs", 20, "--out", out)
    assert code == 0, text
    assert out.read_text() == (EXAMPLES / f"{world}.yaml").read_text()


def test_the_own_world_study_probes_scenarios_that_load(monkeypatch):
    from doe.design.spec import StudySpec

    root = EXAMPLES.parents[1]
    monkeypatch.chdir(root)
    spec = StudySpec.load(root / "studies" / "own-world.yaml")
    for name in spec.base["probes"]["world"]["scenarios"]:
        assert load_scenario(name).pair_count == 20
