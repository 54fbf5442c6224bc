"""Pictures: `doe scenario show` writes a PNG (and a GIF), `doe scenario list`, NavEnv frames.

The pictures are checked against the scenario's geometry: the arena's outline, found in the
picture by its colour, gives the metres-to-pixels map, and the pixels where a known obstacle,
goal, robot or beam must be drawn are read back.
"""

import re
import sys
from collections.abc import Callable

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from doe.cli import app, main
from sim import load_scenario, render

runner = CliRunner()


def rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])


def pixel_of(picture: np.ndarray, width: float, height: float) -> Callable[[float, float], tuple]:
    """(x, y) in metres -> (row, column) of ``picture``, from the arena's outline: the rows and
    columns that are mostly wall colour are its four sides (x = 0, width; y = 0, height)."""
    wall = (picture == rgb(render.WALL)).all(axis=2)

    def sides(counts: np.ndarray) -> list[float]:
        lines = np.flatnonzero(counts >= 0.5 * counts.max())
        return [g.mean() for g in np.split(lines, np.flatnonzero(np.diff(lines) > 1) + 1)]

    (top, bottom), (left, right) = sides(wall.sum(axis=1)), sides(wall.sum(axis=0))
    # equal axes: as many pixels per metre across as up
    assert (right - left) / width == pytest.approx((bottom - top) / height, rel=0.01)
    return lambda x, y: (
        round(bottom - y / height * (bottom - top)),
        round(left + x / width * (right - left)),
    )


def test_scenario_show_writes_png_and_gif(tmp_path):
    png, gif = tmp_path / "pics" / "lab.png", tmp_path / "pics" / "lab.gif"  # beside the PNG
    result = runner.invoke(
        app,
        ["scenario", "show", "lab", "--out", str(png), "--gif", "--every", "4"],
        env={"COLUMNS": "500"},
    )
    assert result.exit_code == 0, result.output
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 300
        pixels = np.asarray(im.convert("RGB")).astype(int)
    at = pixel_of(pixels, 2.5, 2.0)  # lab.yaml: a 2.5 x 2.0 m arena
    for box_centre in [(0.95, 1.1), (1.65, 0.45), (1.75, 1.4)]:  # its three rects
        np.testing.assert_array_equal(pixels[at(*box_centre)], rgb(render.OBSTACLE))
    # the moving disc (radius 0.11) at its first waypoint (1.3, 0.2), alpha 0.9 over white
    disc = pixels[at(1.3 + 0.055, 0.2)]
    np.testing.assert_allclose(disc, 0.9 * rgb(render.MOVING) + 0.1 * 255, atol=2)
    np.testing.assert_array_equal(pixels[at(2.2, 1.7)], rgb(render.GOAL))  # the goal's star
    np.testing.assert_array_equal(pixels[at(2.3, 0.2)], [255, 255, 255])  # free floor
    # the episode's path starts at the start (0.3, 0.3), drawn in the first trajectory colour
    np.testing.assert_array_equal(pixels[at(0.3, 0.3)], rgb(render.TRAJECTORY_COLORS[0]))

    steps = int(re.search(r"\((\d+) steps", result.output).group(1))
    with Image.open(gif) as im:  # states 0, 4, 8, ... and the last one
        assert im.format == "GIF"
        assert im.n_frames == len(range(0, steps + 1, 4)) + (steps % 4 != 0) > 1


def test_scenario_list_names_every_scenario():
    result = runner.invoke(app, ["scenario", "list"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for name in ("train", "test", "E1-1", "E2-4", "lab"):
        assert name in result.output


def test_bad_scenario_or_file_name_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    for args in (
        ["nowhere", "--out", str(tmp_path / "x.png")],
        ["train", "--out", str(tmp_path / "x.jpg")],
        ["train", "--out", str(tmp_path / "x.png"), "--gif", "--every", "0"],
    ):
        monkeypatch.setattr(sys, "argv", ["doe", "scenario", "show", *args])
        with pytest.raises(SystemExit) as exit_:
            main()
        assert exit_.value.code == 2 and "error:" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_frame_draws_the_robot_and_each_beam_at_its_range():
    sc = load_scenario("train")
    x, y, heading = 2.2, 1.4, 0.3
    ranges = 0.3 + 0.03 * np.arange(24)  # beam k: 0.3 + 0.03 k m, 15 k degrees from the heading
    robot = render.frame(sc, np.array([x, y, heading]), None)
    beams = render.frame(sc, np.array([x, y, heading]), None, ranges=ranges)
    assert robot.dtype == np.uint8 and robot.shape[2] == 3 and robot.shape == beams.shape
    at = pixel_of(robot.astype(int), 5.0, 3.0)

    def along(angle: float, d: float) -> tuple[float, float]:
        return x + d * np.cos(angle), y + d * np.sin(angle)

    # the robot's disc (radius 0.105), with a white line from its centre along its heading
    side = robot[at(*along(heading + np.pi / 2, 0.06))]
    behind = robot[at(*along(heading + np.pi, 0.06))]
    np.testing.assert_array_equal(side, rgb(render.ROBOT))
    np.testing.assert_array_equal(behind, rgb(render.ROBOT))
    r, c = at(*along(heading, 0.1))
    assert (robot[r - 1 : r + 2, c - 1 : c + 2] == 255).all(axis=2).any()

    changed = (robot != beams).any(axis=2)

    def drawn(point: tuple[float, float]) -> bool:
        r, c = at(*point)
        return bool(changed[r - 1 : r + 2, c - 1 : c + 2].any())

    for k, length in enumerate(ranges):
        angle = heading + k * np.pi / 12
        for d in np.linspace(0.2, length - 0.03, 5):
            assert drawn(along(angle, d)), (k, d)
        for d in (length + 0.05, length + 0.1):
            assert not drawn(along(angle, d)), (k, d)
