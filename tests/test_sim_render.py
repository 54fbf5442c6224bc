"""Pictures: `doe scenario show` writes a PNG (and a GIF), `doe scenario list`, NavEnv frames."""

import sys

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from doe.cli import app, main
from sim import load_scenario, render

runner = CliRunner()


def test_scenario_show_writes_png_and_gif(tmp_path):
    png, gif = tmp_path / "pics" / "lab.png", tmp_path / "pics" / "lab.gif"  # beside the PNG
    result = runner.invoke(
        app, ["scenario", "show", "lab", "--out", str(png), "--gif", "--every", "4"]
    )
    assert result.exit_code == 0, result.output
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 300
        pixels = np.asarray(im.convert("RGB"))
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10  # a drawing, not a blank page
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames > 1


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


def test_frame_is_an_rgb_picture_that_shows_the_beams():
    sc = load_scenario("train")
    robot = render.frame(sc, np.array([2.2, 1.4, 0.0]), None)
    beams = render.frame(sc, np.array([2.2, 1.4, 0.0]), None, ranges=np.full(24, 1.0))
    assert robot.dtype == np.uint8 and robot.shape[2] == 3
    assert robot.shape == beams.shape and (robot != beams).any()
