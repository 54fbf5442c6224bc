"""Response-surface designs and augmented studies against formulas and brute force.

CCD axial distances: rotatable alpha = F^(1/4); orthogonal blocking alpha =
sqrt(F (2k + n_s0) / (2 (F + n_c0))) (Montgomery, Design and Analysis of Experiments, 8th ed.,
11.4.3). Rotatability: Box and Behnken (1960): their designs for 4 and 7 factors are rotatable,
the one for 3 is not. Fold-overs: the defining relation and alias chains of the combined design
found by enumerating every word (product column constant over all its runs) and every column.
"""

import itertools

import numpy as np
import pandas as pd
import pydoe
import pytest
import yaml

from doe.design.augment import Augment, augment_portion, combined_cube, with_entry
from doe.design.spec import StudySpec
from doe.design.surface import blocks_orthogonal, rotatable
from doe.design.terms import term_label
from doe.run.jobs import study_jobs
from navdoe.errors import InputError
from tests.doe_cli import TINY

FACTORS = {f"a{i}": {"low": 0.1 * i, "high": 0.1 * i + 0.4, "path": f"reward.a{i}"}
           for i in range(1, 6)}


def spec_of(design: dict, k: int = 3, augment: list | None = None, **extra) -> StudySpec:
    data = {"name": "s", "seed": 7, "factors": dict(list(FACTORS.items())[:k]), "design": design,
            **({"augment": augment} if augment else {}), **extra}
    return StudySpec.from_yaml(yaml.safe_dump(data, sort_keys=False), "s.yaml")


def coded(spec: StudySpec, replicate_one: bool = False) -> np.ndarray:
    runs = spec.runs[spec.runs.replicate == 1] if replicate_one else spec.runs
    return runs[[f"{n}_coded" for n in spec.factor_names]].to_numpy(float)


def axial_alpha(x: np.ndarray) -> float:
    axial = (np.count_nonzero(x, axis=1) == 1) & ~np.all(np.abs(x) == 1, axis=1)
    return float(np.abs(x[axial]).max())


@pytest.mark.parametrize("k, design, cube_runs", [
    (2, {}, 4), (3, {}, 8), (4, {}, 16), (5, {"resolution": 5}, 16)])
def test_rotatable_ccd_has_alpha_fourth_root_of_the_cube(k, design, cube_runs):
    spec = spec_of({"type": "ccd", "alpha": "rotatable", "center_points": 3, **design}, k)
    x = coded(spec)
    assert axial_alpha(x) == pytest.approx(cube_runs ** 0.25, rel=1e-12)
    assert len(x) == cube_runs + 2 * k + 3
    assert rotatable(x)
    face = coded(spec_of({"type": "ccd", "alpha": "face", "center_points": 3, **design}, k))
    assert axial_alpha(face) == 1 and not rotatable(face)


@pytest.mark.parametrize("k, n_c0, n_s0", [(2, 3, 3), (3, 4, 2), (3, 2, 2), (4, 4, 2)])
def test_orthogonal_alpha_blocks_the_cube_and_the_axial_points_orthogonally(k, n_c0, n_s0):
    spec = spec_of({"type": "ccd", "alpha": "orthogonal", "blocks": True, "center_points": n_c0,
                    "axial_center_points": n_s0}, k)
    f = 2 ** k
    expected = np.sqrt(f * (2 * k + n_s0) / (2 * (f + n_c0)))
    x = coded(spec)
    assert axial_alpha(x) == pytest.approx(expected, rel=1e-12)
    block = spec.runs.block.to_numpy()
    assert sorted(set(block)) == [1, 2] and blocks_orthogonal(x, block)
    other = spec_of({"type": "ccd", "alpha": float(expected * 1.1), "blocks": True,
                     "center_points": n_c0, "axial_center_points": n_s0}, k)
    assert not blocks_orthogonal(coded(other), other.runs.block.to_numpy())


def test_montgomerys_two_block_ccd_is_rotatable_and_orthogonally_blocked():
    # Montgomery 11.4.3: the 2-factor CCD with 3 center runs in each block, alpha = 1.414
    spec = spec_of({"type": "ccd", "alpha": "orthogonal", "blocks": True, "center_points": 3,
                    "axial_center_points": 3}, 2)
    x = coded(spec)
    assert axial_alpha(x) == pytest.approx(np.sqrt(2))
    assert rotatable(x) and blocks_orthogonal(x, spec.runs.block.to_numpy())


@pytest.mark.parametrize("k, is_rotatable", [(3, False), (4, True), (5, False)])
def test_box_behnken_is_pydoes_and_rotatable_for_four_factors(k, is_rotatable):
    spec = spec_of({"type": "box-behnken", "center_points": 3}, k)
    x = coded(spec)
    assert np.array_equal(x, pydoe.bbdesign(k, center=3))
    assert rotatable(x) == is_rotatable
    assert list(spec.runs.center_point) == [int(not row.any()) for row in x]


def test_design_csv_holds_coded_and_actual_levels_of_axial_points():
    spec = spec_of({"type": "ccd", "center_points": 2, "replicates": 2}, 2)
    table = spec.design_table()
    assert list(table.columns) == ["std_order", "run_order", "a1", "a2", "a1_coded", "a2_coded",
                                   "center_point"]
    for name, f in spec.factors.items():
        mid, half = (f.low + f.high) / 2, (f.high - f.low) / 2
        assert np.allclose(table[name].astype(float), mid + table[f"{name}_coded"].astype(float)
                           * half)
    assert sorted(set(table.a1_coded.astype(float).round(6))) == [-1.414214, -1, 0, 1, 1.414214]
    assert sorted(table.run_order) == list(range(1, 2 * 10 + 1))
    text = table.to_csv(index=False)
    assert ",-1,-1," in text and "1.4142135623730951" in text and ",-1.0," not in text
    jobs = study_jobs(spec)
    assert len({j.job_id for j in jobs}) == len({j.seed for j in jobs}) == 20


@pytest.mark.parametrize("design, k, key, message", [
    ({"type": "box-behnken", "center_points": 3}, 2, "design.type", "three or more"),
    ({"type": "box-behnken"}, 3, "design.center_points", "at least one center run"),
    ({"type": "ccd"}, 2, "design.center_points", "at least one center run"),
    ({"type": "full", "alpha": "face"}, 2, "design.alpha", "only with type: ccd"),
    ({"type": "ccd", "center_points": 1, "alpha": -1.0}, 2, "design.alpha", "positive"),
    ({"type": "ccd", "center_points": 1, "alpha": "wide"}, 2, "design.alpha", "rotatable"),
])
def test_bad_surface_designs_are_refused(design, k, key, message):
    with pytest.raises(InputError) as err:
        spec_of(design, k)
    assert err.value.key == key and message in err.value.expected


def test_an_axial_level_the_config_refuses_is_named():
    # a learning rate must be positive: from 0.01 to 0.2 puts a rotatable axial point at
    # 0.105 - 1.414 x 0.095 < 0
    data = {"name": "s", "factors": {"a1": {"low": 0.01, "high": 0.2, "path": "dqn.lr"},
                                     "a2": {"low": 1, "high": 2, "path": "reward.a2"}},
            "design": {"type": "ccd", "center_points": 1}}
    with pytest.raises(InputError) as err:
        StudySpec.from_yaml(yaml.safe_dump(data), "s.yaml")
    assert err.value.key == "factors.a1" and "alpha: face" in err.value.expected


# -- fold-overs by brute force ---------------------------------------------------------------

def words_by_enumeration(x: np.ndarray) -> dict[frozenset, int]:
    """Every word (set of factors) whose product column is constant over the runs: its sign."""
    k = x.shape[1]
    out = {}
    for r in range(1, k + 1):
        for word in itertools.combinations(range(k), r):
            column = x[:, list(word)].prod(axis=1)
            if np.all(column == column[0]):
                out[frozenset(word)] = int(column[0])
    return out


def aliases_by_enumeration(x: np.ndarray, names: list[str], order: int = 3) -> dict[str, set]:
    """For each effect up to ``order``, the other effects whose columns equal +/- its column."""
    k = x.shape[1]
    effects = [frozenset(c) for r in range(1, order + 1)
               for c in itertools.combinations(range(k), r)]
    columns = {e: x[:, sorted(e)].prod(axis=1) for e in effects}
    return {term_label(e, names): {("-" if columns[e] @ columns[f] < 0 else "")
                                   + term_label(f, names) for f in effects
                                   if f != e and abs(columns[e] @ columns[f]) == len(x)}
            for e in effects}


FRACTIONS = [
    ({"type": "fractional", "generators": ["D = AB", "E = AC"]}, 5, None),     # III -> IV
    ({"type": "fractional", "generators": ["D = AB", "E = AC"]}, 5, ["a1"]),
    ({"type": "fractional", "generators": ["D = -AB", "E = BC"]}, 5, ["a2", "a4"]),
    ({"type": "fractional", "resolution": 4}, 5, None),                        # V stays V
    ({"type": "fractional", "generators": ["C = AB"]}, 3, None),               # -> full
]


@pytest.mark.parametrize("design, k, factors", FRACTIONS)
def test_foldover_relation_resolution_and_aliases_match_brute_force(design, k, factors):
    before = spec_of(design, k)
    entry = {"with": "foldover", **({"factors": factors} if factors else {})}
    spec = spec_of(design, k, augment=[entry])
    x = coded(spec)
    assert len(x) == 2 * len(coded(before))
    cube = combined_cube(spec.base_design, spec.runs)
    expected = words_by_enumeration(x)
    assert {w: s for s, w in cube.defining_relation} == expected
    assert cube.resolution == (min(map(len, expected)) if expected else None)
    brute = aliases_by_enumeration(x, spec.factor_names)
    for row in cube.alias_table(3).itertuples(index=False):
        listed = set(row.aliases.split(" = ")) if row.aliases else set()
        assert listed == brute[row.effect], row.effect
    # Montgomery 8.6: a full fold-over keeps exactly the words of even length
    if factors is None:
        assert {w for _, w in cube.defining_relation} == {
            w for _, w in before.two_level_design.defining_relation if len(w) % 2 == 0}


def test_augmenting_keeps_every_earlier_job_and_adds_new_ones():
    design = {"type": "fractional", "generators": ["D = AB", "E = AC"], "replicates": 2}
    before = spec_of(design, 5)
    steps = [{"with": "center", "center_points": 2}, {"with": "foldover"},
             {"with": "axial", "alpha": "face", "factors": ["a1", "a2"]}]
    for n in range(1, len(steps) + 1):
        after = spec_of(design, 5, augment=steps[:n])
        old = {j.job_id: j for j in study_jobs(before)}
        new = {j.job_id: j for j in study_jobs(after)}
        assert all(new[i] == j for i, j in old.items())  # same id, seed, levels, orders
        added = [j for i, j in new.items() if i not in old]
        assert len({j.seed for j in new.values()}) == len(new)
        assert {j.block for j in added} == {int(before.runs.block.max()) + 1}
        assert min(j.run_order for j in added) == len(old) + 1
        before = after
    assert len(study_jobs(after)) == 2 * (8 + 2 + 8 + 4)


def test_axial_block_alpha_by_formula():
    design = {"type": "full", "center_points": 3}
    rot = spec_of(design, 3, augment=[{"with": "axial", "center_points": 2}])
    assert axial_alpha(coded(rot)) == pytest.approx(8 ** 0.25)
    assert rotatable(coded(rot))
    orth = spec_of(design, 3, augment=[{"with": "axial", "alpha": "orthogonal",
                                        "center_points": 2}])
    x = coded(orth)
    assert axial_alpha(x) == pytest.approx(np.sqrt(8 * (6 + 2) / (2 * (8 + 3))))
    assert blocks_orthogonal(x, orth.runs.block.to_numpy())
    assert not blocks_orthogonal(coded(rot), rot.runs.block.to_numpy())


@pytest.mark.parametrize("design, entry, message", [
    ({"type": "full"}, {"with": "foldover"}, "full factorial"),
    ({"type": "fractional", "generators": ["C = AB"]}, {"with": "axial"}, "resolution III"),
    ({"type": "plackett_burman"}, {"with": "axial"}, "Plackett-Burman"),
    ({"type": "full"}, {"with": "axial", "factors": ["a9"]}, "'a9' is not one"),
    ({"type": "full"}, {"with": "center", "alpha": "face"}, "alpha only with axial"),
    ({"type": "ccd", "center_points": 1}, {"with": "axial"}, "response-surface design"),
])
def test_bad_augmentations_are_refused(design, entry, message):
    with pytest.raises(InputError) as err:
        spec_of(design, 3, augment=[entry])
    assert err.value.key == "augment.0" and message in err.value.expected


def test_axial_after_axial_is_refused():
    spec = spec_of({"type": "full"}, 2, augment=[{"with": "axial", "center_points": 1}])
    with pytest.raises(ValueError, match="has some already"):
        augment_portion(Augment.model_validate({"with": "axial"}), spec.base_design, spec.runs)


def test_entries_are_appended_to_the_yaml_keeping_its_comments():
    text = "name: t  # a study\n" + yaml.safe_dump({k: v for k, v in TINY.items() if k != "name"})
    once = with_entry(text, Augment.model_validate({"with": "center", "center_points": 2}))
    twice = with_entry(once, Augment.model_validate({"with": "foldover", "factors": ["a2"]}))
    assert twice.startswith(text.rstrip()) and "# a study" in twice
    assert yaml.safe_load(twice)["augment"] == [{"with": "center", "center_points": 2},
                                                {"with": "foldover", "factors": ["a2"]}]
    spec = StudySpec.from_yaml(twice, "t.yaml")
    assert [e.kind for e in spec.augment] == ["center", "foldover"]
    assert pd.Series(spec.runs.block).max() == 3
