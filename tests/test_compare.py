"""`doe compare`: the DoE route, TPE and random search at equal trainings on a trainer whose
optimum is known; every method's confirmed value is the known function at its settings (within
the noise), and each approaches the optimum."""

from __future__ import annotations

import numpy as np
import pandas as pd
from doe_cli import run
from test_trainer import study

# score = 10 + 2 a - 1.5 b + N(0, 0.3), a and b coded from x in [1, 2] and y in [0, 5]: the
# maximum, 13.5, is at the corner x = 2, y = 0; the center gives 10
KNOWN = """
import numpy as np


def train(config, out_dir, seed):
    a, b = (config["x"] - 1.5) / 0.5, (config["y"] - 2.5) / 2.5
    return {"score": 10 + 2 * a - 1.5 * b + np.random.default_rng(seed).normal(0, 0.3)}
"""
FACTORS = {"x": {"low": 1, "high": 2, "path": "x"}, "y": {"low": 0, "high": 5, "path": "y"}}
NOISE = 0.3


def truth(x: float, y: float) -> float:
    return 10 + 2 * (x - 1.5) / 0.5 - 1.5 * (y - 2.5) / 2.5


def test_compare_confirms_each_method_near_the_known_optimum(tmp_path):
    spec_file = study(tmp_path / "spec", "known_optimum", KNOWN, FACTORS,
                      design={"replicates": 4})  # 16 trainings: each optimizer gets 16 trials
    out = tmp_path / "out"
    code, text = run("compare", spec_file, "--out", out, "--seeds", "3", "--jobs", "2")
    assert code == 0, text
    table = pd.read_csv(out / "compare" / "compare.csv").set_index("method")
    assert list(table.index) == ["doe", "tpe", "random"]
    assert (table.trainings == 16).all() and (table.agents == 3).all()
    assert table.response.eq("score").all()
    # the two-level model finds the corner exactly
    assert (table.loc["doe", "x"], table.loc["doe", "y"]) == (2, 0)
    for method, row in table.iterrows():
        # what the confirmation measures is the function at the method's settings
        assert abs(row.confirmed_mean - truth(row.x, row.y)) < 3 * NOISE / np.sqrt(3), method
        assert row.ci_low < row.confirmed_mean < row.ci_high
        # and every method got most of the way from the center (10) to the optimum (13.5)
        assert truth(row.x, row.y) > 12.5, (method, row.x, row.y)
    trials = pd.read_csv(out / "tune" / "tpe" / "trials.csv")
    assert len(trials) == 16 and trials.x.between(1, 2).all()
    assert table.loc["tpe", "expected"] == trials.score.max()
    assert (out / "compare" / "compare.png").stat().st_size > 0
    # a method with an earlier method's settings shares its agents (and so its values)
    settings = table[["x", "y"]].apply(tuple, axis=1)
    trained = {m for m in table.index if (out / "compare" / m / "confirm").is_dir()}
    assert trained == set(settings.drop_duplicates().index)
    for method in trained:
        assert len(list((out / "compare" / method / "confirm").glob("agent-*"))) == 3
    if settings.tpe == settings.random:
        assert table.loc["tpe", "confirmed_mean"] == table.loc["random", "confirmed_mean"]
    # rerun: everything is reused, the same table comes out
    before = (out / "compare" / "compare.csv").read_bytes()
    code, text = run("compare", spec_file, "--out", out, "--seeds", "3", "--jobs", "2")
    assert code == 0 and "; 0 to run" in text, text
    assert (out / "compare" / "compare.csv").read_bytes() == before


def test_compare_refuses_too_few_confirmation_agents(tmp_path):
    spec_file = study(tmp_path / "spec", "known_optimum2", KNOWN, FACTORS)
    code, text = run("compare", spec_file, "--out", tmp_path / "out", "--seeds", "1")
    assert code == 2 and "--seeds" in text and "at least 2" in text, text
    assert not (tmp_path / "out").exists()
