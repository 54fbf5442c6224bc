"""`doe augment`: bad requests exit 2 and change nothing; a fold-over of a trained study trains
only the new block and keeps every finished job."""

from pathlib import Path

import pandas as pd
import pytest
import yaml

from tests.doe_cli import TINY, run


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def planned(tmp_path: Path, design: dict) -> Path:
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump({**TINY, "design": design}, sort_keys=False))
    code, out = run("plan", spec, "--out", tmp_path / "s")
    assert code == 0, out
    return tmp_path / "s"


FRACTION = TINY["design"]  # 2^(3-1), C = AB: resolution III

BAD = [
    (FRACTION, ["--with", "foldover", "--factors", "a2,a9"], "--factors", "a9"),
    (FRACTION, ["--with", "axial"], "--with axial", "resolution III"),
    ({"type": "full"}, ["--with", "foldover"], "--with foldover", "full factorial"),
    (FRACTION, ["--with", "sideways"], "--with", "center, foldover, axial"),
    (FRACTION, ["--with", "center", "--alpha", "face"], "--with center", "alpha only"),
    ({"type": "full"}, ["--with", "axial", "--alpha", "-2"], "--alpha", "positive"),
    ({"type": "full"}, ["--with", "axial", "--alpha", "wide"], "--alpha", "rotatable"),
    (FRACTION, ["--with", "center", "--center-points", "-1"], "--center-points", ">= 0"),
    (FRACTION, ["--with", "center", "--factors", "a2"], "--with center", "no factors"),
]


@pytest.mark.parametrize("design, args, key, expected", BAD, ids=[b[3] for b in BAD])
def test_bad_requests_exit_2_with_one_message_and_change_nothing(tmp_path, design, args, key,
                                                                 expected):
    folder = planned(tmp_path, design)
    before = snapshot(folder)
    code, out = run("augment", folder, *args)
    assert code == 2, out
    assert key in out and expected in out and "\n" not in out.strip()
    assert snapshot(folder) == before


def test_augment_prints_the_properties_and_grows_the_design(tmp_path):
    folder = planned(tmp_path, FRACTION)
    design = pd.read_csv(folder / "design.csv")
    code, out = run("augment", folder, "--with", "foldover")
    assert code == 0, out
    assert "2^3 full factorial" in out and "8 runs" in out  # C = AB folded: the full 2^3
    code, out = run("augment", folder, "--with", "axial", "--alpha", "rotatable",
                    "--center-points", "2")
    assert code == 0, out
    assert "alpha = 1.68179" in out and "Rotatable: yes" in out
    assert "Full second-order model estimable: yes" in out
    grown = pd.read_csv(folder / "design.csv")
    assert len(grown) == len(design) + 4 + 6 + 2
    first = grown.iloc[:len(design)]
    assert first[design.columns].astype(float).equals(design.astype(float))
    assert list(grown.block) == [1] * 4 + [2] * 4 + [3] * 8
    assert yaml.safe_load((folder / "study.yaml").read_text())["augment"] == [
        {"with": "foldover"}, {"with": "axial", "center_points": 2, "alpha": "rotatable"}]


def test_a_fold_over_trains_only_the_new_block(tmp_path):
    spec = tmp_path / "tiny.yaml"
    spec.write_text(yaml.safe_dump(TINY, sort_keys=False))
    folder = tmp_path / "tiny"
    code, out = run("run", spec, "--out", folder, "--jobs", "2", "--no-analyze")
    assert code == 0, out
    states = {p.parent.name: p.read_bytes() for p in folder.glob("jobs/*/state.json")}
    assert len(states) == 4
    code, out = run("augment", folder, "--with", "foldover")
    assert code == 0, out
    code, out = run("run", spec, "--out", folder, "--no-analyze")  # the spec without the block
    assert code == 2 and "doe augment" in out
    code, out = run("run", folder, "--jobs", "2")
    assert code == 0, out
    after = {p.parent.name: p.read_bytes() for p in folder.glob("jobs/*/state.json")}
    assert len(after) == 8 and all(after[j] == s for j, s in states.items())
    results = pd.read_csv(folder / "results.csv")
    assert sorted(results.block.unique()) == [1, 2] and results.std_order.nunique() == 8
    effects = pd.read_csv(folder / "analysis" / "effects.csv")
    assert "Block 1" in set(effects.term) and "a2:a3" in set(effects.term)  # now estimable


def test_plan_prints_a_box_behnken_design_and_its_properties(tmp_path):
    spec = tmp_path / "bbd.yaml"
    spec.write_text(yaml.safe_dump({**TINY, "design": {"type": "box-behnken",
                                                       "center_points": 3}}, sort_keys=False))
    code, out = run("plan", spec, "--out", tmp_path / "bbd")
    assert code == 0, out
    assert "Box-Behnken design, 3 factors, 3 center run(s)" in out and "15 trainings" in out
    assert "Rotatable: no" in out and "Full second-order model estimable: yes" in out
    design = pd.read_csv(tmp_path / "bbd" / "design.csv")
    assert len(design) == 15 and design.center_point.sum() == 3
