"""sim.sdf: Gazebo worlds read as 2-D boxes and cylinders, checked against footprints computed
by hand from the poses written in the test worlds."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from navdoe.errors import InputError
from sim.sdf import box_corners, read_world

WORLDS = Path(__file__).parent / "data" / "worlds"
MODELS = WORLDS / "models"


def rot(deg: float) -> np.ndarray:
    """The 2-D rotation by ``deg`` degrees, written out."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s], [s, c]])


def rectangle(centre: np.ndarray, sx: float, sy: float, deg: float) -> np.ndarray:
    """The 4 corners of an sx by sy rectangle centred at ``centre``, turned by ``deg``."""
    local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2
    return centre + local @ rot(deg).T


def same_corners(got: np.ndarray, expected: np.ndarray) -> None:
    """The same 4 points, in any order."""
    order = np.lexsort(np.round(got, 9).T)
    np.testing.assert_allclose(got[order], expected[np.lexsort(np.round(expected, 9).T)], atol=1e-9)


def world(tmp_path: Path, body: str, name: str = "w.world") -> Path:
    """A world file holding ``body`` (models, includes) in its <world>."""
    path = tmp_path / name
    path.write_text(
        f'<?xml version="1.0"?>\n<sdf version="1.7"><world name="w">{body}</world></sdf>\n',
        encoding="utf-8",
    )
    return path


def static_model(name: str, pose: str, geometry: str, link_pose: str = "") -> str:
    return (
        f"<model name='{name}'><static>true</static><pose>{pose}</pose>"
        f"<link name='link'><pose>{link_pose}</pose><collision name='c'>"
        f"<geometry>{geometry}</geometry></collision></link></model>"
    )


BOX = "<box><size>0.6 0.1 0.3</size></box>"
CYLINDER = "<cylinder><radius>0.2</radius><length>0.15</length></cylinder>"


# --- the test world -------------------------------------------------------------------------


def test_world_imports_to_its_shapes():
    shapes = read_world(WORLDS / "shapes.world", models=[MODELS])
    assert shapes.boxes.shape == (2, 5) and shapes.cylinders.shape == (1, 3)
    corners = box_corners(shapes.boxes)

    # crate_stack: model at (2, 1) turned 40 deg; link at (0.5, 0) in it, turned 15 deg;
    # collision at (0, 0.2) in the link, turned 30 deg: 85 deg in all
    link = np.array([2.0, 1.0]) + rot(40) @ np.array([0.5, 0.0])
    crate = link + rot(40 + 15) @ np.array([0.0, 0.2])
    same_corners(corners[0], rectangle(crate, 0.4, 0.2, 85))
    np.testing.assert_allclose(shapes.boxes[0], [*crate, 0.4, 0.2, math.radians(85)])

    # pillar_a: the include's pose (4, -2, 45 deg) replaces the model's own (100, 100); the
    # collision sits 0.1 m along the model's x
    pillar = np.array([4.0, -2.0]) + rot(45) @ np.array([0.1, 0.0])
    same_corners(corners[1], rectangle(pillar, 0.3, 0.2, 45))

    np.testing.assert_allclose(shapes.cylinders, [[-1.0, 0.5, 0.1]])


def test_world_warns_about_the_mesh_and_the_moving_model_only():
    warnings = read_world(WORLDS / "shapes.world", models=[MODELS]).warnings
    assert len(warnings) == 2
    assert "'statue'" in warnings[0] and "mesh" in warnings[0]
    assert "'cart'" in warnings[1] and "not static" in warnings[1]


def test_without_the_model_folder_the_include_is_named(tmp_path):
    shapes = read_world(WORLDS / "shapes.world")
    assert len(shapes.boxes) == 1
    assert any("model://pillar" in w and "not found" in w for w in shapes.warnings)
    assert not any("model://sun" in w for w in shapes.warnings)  # Gazebo's stock light


def test_box_corners_are_counterclockwise():
    corners = box_corners(np.array([[1.0, 2.0, 0.4, 0.2, 0.3], [0.0, 0.0, 1.0, 3.0, -1.2]]))
    x, y = corners[..., 0], corners[..., 1]
    area = 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)
    np.testing.assert_allclose(area, [0.4 * 0.2, 1.0 * 3.0])


# --- poses and footprints -------------------------------------------------------------------


@pytest.mark.parametrize(
    "pose, footprint",
    [
        ("1 2 0.05 1.5707963267948966 0 0", (0.6, 0.3, 0)),  # roll 90: y up, z along -y
        ("1 2 0.3 0 1.5707963267948966 0", (0.3, 0.1, 0)),  # pitch 90: x up, z along x
        ("1 2 0.15 3.141592653589793 0 0", (0.6, 0.1, 0)),  # upside down: same footprint
        ("1 2 0.05 1.5707963267948966 0 0.5", (0.6, 0.3, math.degrees(0.5))),  # then yawed
    ],
)
def test_box_on_its_side_gives_the_permuted_footprint(tmp_path, pose, footprint):
    shapes = read_world(world(tmp_path, static_model("b", pose, BOX)))
    sx, sy, deg = footprint
    same_corners(box_corners(shapes.boxes)[0], rectangle(np.array([1.0, 2.0]), sx, sy, deg))
    assert shapes.warnings == []


def test_tilted_box_is_skipped(tmp_path):
    body = static_model("leaning", "0 0 0.1 0.7853981633974483 0 0", BOX)
    body += static_model("upright", "3 0 0.1 0 0 0", BOX)
    shapes = read_world(world(tmp_path, body))
    assert len(shapes.boxes) == 1 and shapes.boxes[0, 0] == 3.0
    assert len(shapes.warnings) == 1 and "'leaning'" in shapes.warnings[0]
    assert "tilted" in shapes.warnings[0]


def test_cylinder_lying_down_is_skipped(tmp_path):
    body = static_model("log", "0 0 0.1 1.5707963267948966 0 0", CYLINDER)
    body += static_model("drum", "2 1 0.1 3.141592653589793 0 0", CYLINDER)  # upside down
    shapes = read_world(world(tmp_path, body))
    np.testing.assert_allclose(shapes.cylinders, [[2.0, 1.0, 0.2]])
    assert len(shapes.warnings) == 1 and "'log'" in shapes.warnings[0]
    assert "upright" in shapes.warnings[0]


def test_nested_models_compose_their_poses(tmp_path):
    inner = static_model("inner", "1 0 0 0 0 0", BOX).replace("<static>true</static>", "")
    body = (
        "<model name='outer'><static>true</static>"
        "<pose>1 0 0 0 0 1.5707963267948966</pose>"
        f"{inner}</model>"
    )
    shapes = read_world(world(tmp_path, body))
    # inner at (1, 0) in outer, which is at (1, 0) turned 90 deg: (1, 1), long side along y
    same_corners(box_corners(shapes.boxes)[0], rectangle(np.array([1.0, 1.0]), 0.6, 0.1, 90))


def test_degrees_and_quaternion_poses(tmp_path):
    body = static_model("deg", "0 0 0.1 0 0 30", BOX).replace("<pose>", "<pose degrees='true'>", 1)
    q = f"0 0 {math.sin(math.radians(15))} {math.cos(math.radians(15))}"  # 30 deg about z
    body += static_model("quat", f"5 0 0.1 {q}", BOX).replace(
        "<pose>", "<pose rotation_format='quat_xyzw'>", 1
    )
    shapes = read_world(world(tmp_path, body))
    corners = box_corners(shapes.boxes)
    same_corners(corners[0], rectangle(np.array([0.0, 0.0]), 0.6, 0.1, 30))
    same_corners(corners[1], rectangle(np.array([5.0, 0.0]), 0.6, 0.1, 30))


def test_shapes_outside_the_robot_heights_are_skipped(tmp_path):
    body = static_model("shelf", "0 0 1.0 0 0 0", BOX)  # z 0.85 to 1.15
    body += static_model("pit", "1 0 -0.5 0 0 0", BOX)  # z -0.65 to -0.35
    body += static_model("table", "2 0 0.3 0 0 0", BOX)  # z 0.15 to 0.45: meets 0-0.2
    shapes = read_world(world(tmp_path, body))
    assert shapes.boxes[:, 0].tolist() == [2.0]
    assert len(shapes.warnings) == 2
    assert "'shelf'" in shapes.warnings[0] and "above" in shapes.warnings[0]
    assert "'pit'" in shapes.warnings[1] and "below" in shapes.warnings[1]
    taller = read_world(world(tmp_path, body), z_range=(0.0, 2.0))
    assert taller.boxes[:, 0].tolist() == [0.0, 2.0]


def test_other_planes_and_geometries_are_named(tmp_path):
    wall = "<plane><normal>1 0 0</normal><size>5 5</size></plane>"
    body = static_model("wall", "0 0 0 0 0 0", wall)
    body += static_model("ball", "1 0 0 0 0 0", "<sphere><radius>0.1</radius></sphere>")
    body += static_model("floor", "0 0 0 0 0 0", "<plane><normal>0 0 1</normal></plane>")
    body += static_model("box", "3 0 0.1 0 0 0", BOX)
    shapes = read_world(world(tmp_path, body))
    assert len(shapes.warnings) == 2
    assert "'wall'" in shapes.warnings[0] and "plane" in shapes.warnings[0]
    assert "'ball'" in shapes.warnings[1] and "sphere" in shapes.warnings[1]


def test_include_overrides_static_and_uses_model_sdf(tmp_path):
    folder = tmp_path / "models" / "crate"
    folder.mkdir(parents=True)
    (folder / "model.sdf").write_text(
        f"<sdf version='1.6'>{static_model('crate', '0 0 0.1 0 0 0', BOX)}</sdf>", "utf-8"
    )
    body = "<include><uri>model://crate</uri><pose>1 1 0 0 0 0</pose></include>"
    body += "<include><uri>model://crate</uri><name>loose</name><static>false</static></include>"
    body += "<include><uri>model://turtlebot3_burger</uri></include>"
    shapes = read_world(world(tmp_path, body), models=[tmp_path / "models"])
    np.testing.assert_allclose(shapes.boxes[:, :2], [[1.0, 1.0]])
    assert len(shapes.warnings) == 2
    assert "'loose'" in shapes.warnings[0] and "not static" in shapes.warnings[0]
    assert "model://turtlebot3_burger" in shapes.warnings[1]


def test_pose_relative_to_another_frame_is_skipped(tmp_path):
    body = static_model("a", "0 0 0.1 0 0 0", BOX).replace(
        "<pose>", "<pose relative_to='somewhere'>", 1
    )
    body += static_model("b", "2 0 0.1 0 0 0", BOX)
    shapes = read_world(world(tmp_path, body))
    assert len(shapes.boxes) == 1
    assert "'a'" in shapes.warnings[0] and "somewhere" in shapes.warnings[0]


def test_a_model_file_reads_as_a_world(tmp_path):
    path = tmp_path / "model.sdf"
    path.write_text(f"<sdf version='1.6'>{static_model('m', '1 0 0.1 0 0 0', BOX)}</sdf>", "utf-8")
    assert read_world(path).boxes[:, 0].tolist() == [1.0]


# --- bad input ------------------------------------------------------------------------------


def test_world_of_meshes_only_is_refused(tmp_path):
    mesh = "<mesh><uri>model://x/meshes/x.dae</uri></mesh>"
    path = world(tmp_path, static_model("a", "0 0 0 0 0 0", mesh) + static_model("b", "", mesh))
    with pytest.raises(InputError) as err:
        read_world(path)
    assert err.value.key is None and err.value.source == str(path)
    assert "static boxes or cylinders" in str(err.value) and "mesh" in str(err.value)


def test_malformed_xml_is_refused(tmp_path):
    path = tmp_path / "broken.world"
    path.write_text("<sdf><world name='w'><model name='a'></world></sdf>", "utf-8")
    with pytest.raises(InputError, match="well-formed XML"):
        read_world(path)


def test_xml_that_is_not_sdf_is_refused(tmp_path):
    path = tmp_path / "page.world"
    path.write_text("<html><body/></html>", "utf-8")
    with pytest.raises(InputError, match="<sdf>"):
        read_world(path)


def test_missing_world_is_refused(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_world(tmp_path / "absent.world")


@pytest.mark.parametrize(
    "model, key",
    [
        (static_model("a", "0 0 zero 0 0 0", BOX), "model 'a' pose"),
        (static_model("a", "0 0 0", BOX), "model 'a' pose"),
        (static_model("a", "", "<box><size>1 1</size></box>"), "model 'a' link 'link' "),
        (static_model("a", "", "<cylinder><radius>0.1</radius></cylinder>"), "length"),
        ("<model name='a'><static>maybe</static></model>", "model a static"),
    ],
)
def test_bad_numbers_name_the_element(tmp_path, model, key):
    path = world(tmp_path, model)
    with pytest.raises(InputError) as err:
        read_world(path)
    assert key in str(err.value.key) and err.value.source == str(path)
