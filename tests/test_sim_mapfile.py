"""sim.mapfile: ROS map_server maps read with Nav2's semantics, checked against hand-made images
and the TurtleBot3 map that ROBOTIS ships for Nav2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from navdoe.errors import InputError
from sim.mapfile import cell_centre, crop, obstacles, read_map

TB3 = Path(__file__).parent / "data" / "maps" / "turtlebot3_world" / "map.yaml"


def write_map(
    folder: Path, pixels: np.ndarray, image_mode: str | None = None, suffix: str = ".pgm", **meta
) -> Path:
    """A map YAML (resolution 0.1, origin (1, 2)) beside an image of ``pixels`` (row 0 = top)."""
    name = f"map{suffix}"
    Image.fromarray(pixels.astype(np.uint8), mode=image_mode).save(folder / name)
    data = {"image": name, "resolution": 0.1, "origin": [1.0, 2.0, 0.0], **meta}
    path = folder / "map.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def write_yaml(folder: Path, data: object, text: str | None = None) -> Path:
    path = folder / "map.yaml"
    path.write_text(yaml.safe_dump(data) if text is None else text, encoding="utf-8")
    return path


# --- the TurtleBot3 map ---------------------------------------------------------------------


def test_turtlebot3_map_reads_to_its_cells():
    m = read_map(TB3)
    assert m.state.shape == (384, 384)
    assert m.resolution == 0.05 and m.origin == (-10.0, -10.0)
    assert (m.state == 1).sum() == 795
    assert (m.state == 0).sum() == 7939
    assert (m.state == -1).sum() == 384 * 384 - 795 - 7939
    assert m.warnings == []  # free_thresh 0.196: grey 205 is unknown by the thresholds alone
    image = np.asarray(Image.open(TB3.parent / "map.pgm"))
    expected = np.select([image == 0, image == 254], [1, 0], -1)[::-1]  # row 0 at the bottom
    np.testing.assert_array_equal(m.state, expected)
    np.testing.assert_array_equal(
        m.occupancy, np.select([expected == 1, expected == 0], [100, 0], -1)
    )


def test_cell_centre_is_the_map_frame_formula():
    m = read_map(TB3)
    h = 384
    for r, c in [(0, 0), (383, 383), (0, 383), (100, 7), (383, 0)]:
        x, y = cell_centre(m, r, c)
        assert x == pytest.approx(-10.0 + (c + 0.5) * 0.05)
        assert y == pytest.approx(-10.0 + (h - r - 0.5) * 0.05)
    assert cell_centre(m, 0, 0) == pytest.approx((-9.975, 9.175))  # the image's top-left cell
    assert cell_centre(m, 383, 0) == pytest.approx((-9.975, -9.975))  # the origin's cell


def test_image_row_zero_is_the_top(tmp_path):
    pixels = np.full((3, 2), 254)
    pixels[0, 1] = 0  # top right of the image
    m = read_map(write_map(tmp_path, pixels))
    assert m.state[2, 1] == 1 and (m.state == 1).sum() == 1  # the top row of the map
    assert cell_centre(m, 0, 1) == pytest.approx((1.0 + 1.5 * 0.1, 2.0 + 2.5 * 0.1))


# --- Nav2's interpretation ------------------------------------------------------------------


def test_map_saver_pitfall_keeps_grey_205_unknown(tmp_path):
    pixels = np.array([[0, 205, 254], [254, 205, 0]])
    m = read_map(write_map(tmp_path, pixels, free_thresh=0.25, occupied_thresh=0.65))
    np.testing.assert_array_equal(m.state, [[0, -1, 1], [1, -1, 0]])
    np.testing.assert_array_equal(m.occupancy, [[0, -1, 100], [100, -1, 0]])
    assert len(m.warnings) == 1
    assert "205" in m.warnings[0] and "free_thresh 0.25" in m.warnings[0]
    assert "free" in m.warnings[0]


def test_map_saver_palette_with_its_fixed_threshold_has_no_warning(tmp_path):
    pixels = np.array([[0, 205, 254, 255]])
    m = read_map(write_map(tmp_path, pixels, free_thresh=0.196))
    np.testing.assert_array_equal(m.state, [[1, -1, 0, 0]])
    assert m.warnings == []


def test_other_greys_get_the_plain_thresholds(tmp_path):
    # 200 is not in map_saver's palette: p(205) = 50/255 = 0.196 < 0.25, p(200) = 0.216 < 0.25
    pixels = np.array([[0, 205, 254, 200]])
    m = read_map(write_map(tmp_path, pixels, free_thresh=0.25))
    np.testing.assert_array_equal(m.state, [[1, 0, 0, 0]])
    assert m.warnings == []


def test_trinary_thresholds_are_strict(tmp_path):
    # p = (255 - v) / 255: v = 89 -> 0.651 (> 0.65 occupied), 90 -> 0.647 (unknown),
    # v = 192 -> 0.247 (< 0.25 free), 191 -> 0.251 (unknown)
    pixels = np.array([[89, 90, 191, 192]])
    m = read_map(write_map(tmp_path, pixels))  # default thresholds 0.65 / 0.25
    np.testing.assert_array_equal(m.state, [[1, -1, -1, 0]])


def test_negate_swaps_black_and_white(tmp_path):
    pixels = np.array([[0, 255, 128]])  # p = v / 255: 0, 1, 0.502
    m = read_map(write_map(tmp_path, pixels, negate=1))
    np.testing.assert_array_equal(m.state, [[0, 1, -1]])
    m = read_map(write_map(tmp_path, pixels, negate=True))
    np.testing.assert_array_equal(m.state, [[0, 1, -1]])


def test_colour_pixels_take_the_mean_of_their_channels(tmp_path):
    pixels = np.zeros((1, 2, 3))
    pixels[0, 0] = (255, 255, 0)  # mean 170: p = 0.333, unknown
    pixels[0, 1] = (255, 255, 240)  # mean 250: p = 0.0196, free
    m = read_map(write_map(tmp_path, pixels, "RGB", ".png"))
    np.testing.assert_array_equal(m.state, [[-1, 0]])


def test_scale_mode(tmp_path):
    # opaque grey 128: p = 127/255 = 0.498, between 0.25 and 0.65:
    # rint((0.498 - 0.25) / 0.4 * 100) = rint(62.0) = 62; grey 200: p = 0.216 free;
    # a transparent pixel is unknown whatever its colour; alpha is not averaged in
    rgba = np.array(
        [
            [[0, 0, 0, 255], [255, 255, 255, 255], [128, 128, 128, 255]],
            [[200, 200, 200, 255], [0, 0, 0, 0], [255, 255, 255, 128]],
        ]
    )
    m = read_map(write_map(tmp_path, rgba, "RGBA", ".png", mode="scale"))
    # row 0 of the map is the image's bottom row
    np.testing.assert_array_equal(m.state, [[0, -1, -1], [1, 0, -1]])
    np.testing.assert_array_equal(m.occupancy, [[0, -1, -1], [100, 0, 62]])


def test_trinary_mode_averages_alpha_in_as_nav2_does(tmp_path):
    # shade = (R + G + B + A) / 4: opaque black 0.25 -> p 0.75 occupied; transparent white
    # 0.75 -> p 0.25, not below free_thresh 0.25 -> unknown; opaque white 1 -> free
    rgba = np.array([[[0, 0, 0, 255], [255, 255, 255, 0], [255, 255, 255, 255]]])
    m = read_map(write_map(tmp_path, rgba, "RGBA", ".png"))
    np.testing.assert_array_equal(m.state, [[1, -1, 0]])


def test_raw_mode(tmp_path):
    # the grey is the value in percent; above 100 (255 is map_saver's raw unknown) is unknown;
    # state thresholds the value / 100 (0.65 / 0.25); negate does not apply in raw mode
    pixels = np.array([[0, 20, 25, 50, 65, 66, 100, 101, 255]])
    for negate in (0, 1):
        m = read_map(write_map(tmp_path, pixels, mode="raw", negate=negate))
        np.testing.assert_array_equal(m.occupancy, [[0, 20, 25, 50, 65, 66, 100, -1, -1]])
        np.testing.assert_array_equal(m.state, [[0, 0, -1, -1, -1, 1, 1, -1, -1]])


def test_sixteen_bit_pgm(tmp_path):
    Image.fromarray(np.array([[0, 65535, 205 * 257]], dtype=np.uint16)).save(tmp_path / "m.pgm")
    path = write_yaml(tmp_path, {"image": "m.pgm", "resolution": 0.05, "origin": [0, 0, 0]})
    m = read_map(path)
    np.testing.assert_array_equal(m.state, [[1, 0, -1]])  # map_saver's palette, 16-bit
    assert len(m.warnings) == 1


def test_map_arrays_are_read_only():
    m = read_map(TB3)
    with pytest.raises(ValueError):
        m.state[0, 0] = 1


# --- obstacles and crop ---------------------------------------------------------------------


def specks_map(tmp_path: Path) -> Path:
    pixels = np.full((12, 14), 254)
    pixels[2, 2:4] = 0  # a 2-cell speck
    pixels[8, 2:12] = 0  # a 10-cell wall
    pixels[4, 7] = pixels[5, 8] = pixels[6, 9] = 0  # 3 cells touching at corners only
    pixels[2:4, 10] = 205  # a 2-cell unknown patch
    return write_map(tmp_path, pixels, free_thresh=0.196)


def test_min_blob_drops_specks_and_keeps_walls(tmp_path):
    m = read_map(specks_map(tmp_path))
    top = m.state.shape[0] - 1  # image row r is map row top - r
    everything = obstacles(m)
    assert everything.sum() == 2 + 10 + 3 + 2
    mask = obstacles(m, min_blob=4)
    assert not mask[top - 2, 2:4].any()  # the speck went
    assert mask[top - 8, 2:12].all()  # the wall stayed
    assert not mask[top - 4, 7]  # the diagonal group (3 < 4) went
    assert mask[top - 2 : top - 3 - 1 : -1, 10].all()  # unknown cells are not specks
    assert mask.sum() == 10 + 2
    diagonal = obstacles(m, min_blob=3)  # 8-connected: the 3 corner-touching cells are a group
    assert diagonal[top - 4, 7] and diagonal[top - 5, 8] and diagonal[top - 6, 9]
    assert diagonal.sum() == 10 + 3 + 2
    free_unknown = obstacles(m, unknown="free", min_blob=3)
    assert free_unknown.sum() == 10 + 3


def test_obstacles_refuses_bad_arguments():
    m = read_map(TB3)
    with pytest.raises(ValueError):
        obstacles(m, unknown="maybe")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        obstacles(m, min_blob=-1)


def test_crop_frames_the_free_cells(tmp_path):
    pixels = np.full((10, 12), 205)
    pixels[3:6, 4:9] = 254  # image rows 3-5, columns 4-8 free
    pixels[4, 6] = 0
    m = read_map(write_map(tmp_path, pixels, free_thresh=0.196))
    origin, window = crop(m, obstacles(m))
    # map rows (from the bottom) 10 - 1 - 5 = 4 to 6, one cell more each side: rows 3-7, cols 3-9
    assert window.shape == (5, 7)
    assert origin == pytest.approx((1.0 + 3 * 0.1, 2.0 + 3 * 0.1))
    assert window[0].all() and window[-1].all() and window[:, 0].all() and window[:, -1].all()
    inside = np.zeros((3, 5), dtype=bool)
    inside[1, 2] = True  # the occupied cell: image row 4 = map row 5, window row 2
    np.testing.assert_array_equal(window[1:-1, 1:-1], inside)


def test_crop_grows_beyond_the_map_edge(tmp_path):
    pixels = np.full((4, 5), 205)
    pixels[3, 0:2] = 254  # free cells in the bottom-left corner
    m = read_map(write_map(tmp_path, pixels, free_thresh=0.196))
    origin, window = crop(m, obstacles(m, unknown="free"))
    assert origin == pytest.approx((1.0 - 0.1, 2.0 - 0.1))
    assert window.shape == (3, 4)
    assert window.sum() == 3 * 4 - 2  # unknown cells beyond the free ones are outside


def test_crop_turtlebot3_keeps_every_free_cell():
    m = read_map(TB3)
    origin, window = crop(m, obstacles(m))
    image = np.asarray(Image.open(TB3.parent / "map.pgm"))
    rows, cols = np.nonzero(image == 254)
    assert window.shape == (rows.max() - rows.min() + 3, cols.max() - cols.min() + 3)
    assert (~window).sum() == 7939
    bottom_row = 384 - 1 - rows.max()  # the lowest free cell, counted from the bottom
    assert origin == pytest.approx((-10 + (cols.min() - 1) * 0.05, -10 + (bottom_row - 1) * 0.05))


def test_crop_refuses_a_map_without_free_cells(tmp_path):
    m = read_map(write_map(tmp_path, np.array([[0, 205]]), free_thresh=0.196))
    with pytest.raises(InputError) as err:
        crop(m, obstacles(m, unknown="free"))
    assert "free cell" in str(err.value)


# --- bad input ------------------------------------------------------------------------------

GOOD = {"image": "map.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize(
    "change, key",
    [
        ({"image": "nowhere.pgm"}, "image"),
        ({"image": None}, "image"),
        ({"resolution": None}, "resolution"),
        ({"resolution": 0}, "resolution"),
        ({"resolution": -0.05}, "resolution"),
        ({"resolution": "fine"}, "resolution"),
        ({"origin": None}, "origin"),
        ({"origin": [1.0, 2.0]}, "origin"),
        ({"origin": [1.0, 2.0, 0.5]}, "origin"),
        ({"free_thresh": 0.7}, "free_thresh"),
        ({"free_thresh": 0.65}, "free_thresh"),
        ({"free_thresh": -0.1}, "free_thresh"),
        ({"occupied_thresh": 1.5}, "occupied_thresh"),
        ({"occupied_thresh": "high"}, "occupied_thresh"),
        ({"mode": "binary"}, "mode"),
        ({"negate": 2}, "negate"),
    ],
)
def test_bad_yaml_values_name_their_key(tmp_path, change, key):
    Image.fromarray(np.full((2, 2), 254, dtype=np.uint8)).save(tmp_path / "map.pgm")
    data = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    path = write_yaml(tmp_path, data)
    with pytest.raises(InputError) as err:
        read_map(path)
    assert err.value.key == key and err.value.source == str(path)


def test_rotated_origin_says_why(tmp_path):
    Image.fromarray(np.full((2, 2), 254, dtype=np.uint8)).save(tmp_path / "map.pgm")
    with pytest.raises(InputError, match="Nav2's costmaps ignore the yaw"):
        read_map(write_yaml(tmp_path, {**GOOD, "origin": [0, 0, 1.57]}))


@pytest.mark.parametrize(
    "text", ["image: [map.pgm\nresolution: 0.05\n", "- map.pgm\n- 0.05\n", "just a line\n", ""]
)
def test_yaml_that_is_not_a_map_mapping(tmp_path, text):
    path = write_yaml(tmp_path, None, text)
    with pytest.raises(InputError) as err:
        read_map(path)
    assert err.value.key is None and err.value.source == str(path)


def test_missing_yaml(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_map(tmp_path / "absent.yaml")


def test_image_pillow_cannot_read(tmp_path):
    (tmp_path / "map.pgm").write_text("P5 this is not an image", encoding="utf-8")
    with pytest.raises(InputError) as err:
        read_map(write_yaml(tmp_path, GOOD))
    assert err.value.key == "image"


def test_image_with_several_frames(tmp_path):
    frames = [Image.fromarray(np.full((2, 2), v, dtype=np.uint8)) for v in (0, 254)]
    frames[0].save(tmp_path / "map.gif", save_all=True, append_images=frames[1:])
    with pytest.raises(InputError) as err:
        read_map(write_yaml(tmp_path, {**GOOD, "image": "map.gif"}))
    assert err.value.key == "image"


def test_image_of_an_unsupported_kind(tmp_path):
    Image.new("CMYK", (2, 2)).save(tmp_path / "map.tif")
    with pytest.raises(InputError) as err:
        read_map(write_yaml(tmp_path, {**GOOD, "image": "map.tif"}))
    assert err.value.key == "image"
