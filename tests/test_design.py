"""Designs against the published tables: Yates order, standard generators, alias structures.

Sources: NIST/SEMATECH e-Handbook of Statistical Methods, 1.3.5 "Yates Algorithm" (Yates order);
Montgomery, Design and Analysis of Experiments (8th ed.): Table 8.5 (2^(5-1), E = ABCD),
Example 8.1 (2^(4-1), D = ABC), Section 8.4 (2^(5-2), D = AB, E = AC) and Table 8.14 (designs).
"""

import itertools

import numpy as np
import pytest

from doe.design.factorial import (
    Generator,
    fraction_by_resolution,
    fractional_factorial,
    full_factorial,
    parse_generator,
    plackett_burman,
    roman,
    word_letters,
)


def labels(design):
    """Treatment-combination labels ('(1)', 'a', 'abe', ...) of each row."""
    out = []
    for row in design.matrix:
        name = "".join(chr(ord("a") + j) for j, x in enumerate(row) if x > 0)
        out.append(name or "(1)")
    return out


def chains(design, order=3):
    return [" = ".join(("-" if s < 0 else "") + word_letters(w) for s, w in c)
            for c in design.alias_chains(order)]


def test_full_factorial_is_in_yates_order():
    # NIST 1.3.5: for three factors the design matrix is - - -, + - -, - + -, + + -, - - +, ...
    expected = np.array([[-1, -1, -1], [1, -1, -1], [-1, 1, -1], [1, 1, -1],
                         [-1, -1, 1], [1, -1, 1], [-1, 1, 1], [1, 1, 1]])
    assert np.array_equal(full_factorial("ABC").matrix, expected)
    assert labels(full_factorial("ABCD"))[:8] == ["(1)", "a", "b", "ab", "c", "ac", "bc", "abc"]
    d = full_factorial("ABCDE")
    assert d.resolution is None and d.defining_relation == [] and d.runs == 32


def test_half_fraction_of_five_factors_is_resolution_five_with_e_abcd():
    d = fraction_by_resolution(["a1", "a2", "a3", "a4", "a5"], 5)
    assert [g.letters() for g in d.generators] == ["E = ABCD"]
    assert [(s, word_letters(w)) for s, w in d.defining_relation] == [(1, "ABCDE")]
    assert d.resolution == 5 and roman(d.resolution) == "V"
    # Montgomery Table 8.5: the 16 treatment combinations in standard order
    assert labels(d) == ["e", "a", "b", "abe", "c", "ace", "bce", "abc",
                         "d", "ade", "bde", "abd", "cde", "acd", "bcd", "abcde"]
    assert d.describe() == "2^(5-1) fraction, resolution V"
    # resolution IV is not reachable with fewer runs: the same 16-run resolution V design
    assert fraction_by_resolution(list("ABCDE"), 4).resolution == 5


def test_quarter_fraction_of_five_factors_uses_d_ab_e_ac():
    d = fraction_by_resolution(list("ABCDE"), 3)
    assert [g.letters() for g in d.generators] == ["D = AB", "E = AC"]
    assert sorted(word_letters(w) for _, w in d.defining_relation) == ["ABD", "ACE", "BCDE"]
    assert d.resolution == 3 and d.runs == 8
    # Montgomery Section 8.4, the complete alias structure of the 2^(5-2)_III with D = AB, E = AC
    assert chains(d, 5) == [
        "A = BD = CE = ABCDE", "B = AD = CDE = ABCE", "C = AE = BDE = ABCD",
        "D = AB = BCE = ACDE", "E = AC = BCD = ABDE", "BC = DE = ABE = ACD",
        "BE = CD = ABC = ADE"]
    for row in d.matrix:  # D = AB, E = AC row by row
        assert row[3] == row[0] * row[1] and row[4] == row[0] * row[2]


def test_half_fraction_of_four_factors_example_8_1():
    d = fractional_factorial(list("ABCD"), [parse_generator("D = ABC", "ABCD")])
    assert d.resolution == 4
    # Montgomery Example 8.1: (1), ad, bd, ab, cd, ac, bc, abcd
    assert labels(d) == ["(1)", "ad", "bd", "ab", "cd", "ac", "bc", "abcd"]
    assert chains(d) == ["A = BCD", "B = ACD", "C = ABD", "D = ABC",
                         "AB = CD", "AC = BD", "AD = BC"]


def test_six_factor_resolution_four_is_minimum_aberration():
    # Montgomery Table 8.14: 2^(6-2)_IV, 16 runs, three words of length four
    d = fraction_by_resolution(list("ABCDEF"), 4)
    assert d.runs == 16 and d.resolution == 4
    assert sorted(len(w) for _, w in d.defining_relation) == [4, 4, 4]


def test_generator_forms_agree_and_signs_flip_the_column():
    names = ["a1", "a2", "a3", "a4", "a5"]
    by_letters = fractional_factorial(names, [parse_generator("E = ABCD", names)])
    by_names = fractional_factorial(names, [parse_generator("a5 = a1*a2*a3*a4", names)])
    negative = fractional_factorial(names, [parse_generator("E=-ABCD", names)])
    assert np.array_equal(by_letters.matrix, by_names.matrix)
    assert np.array_equal(negative.matrix[:, 4], -by_letters.matrix[:, 4])
    assert np.array_equal(negative.matrix[:, :4], by_letters.matrix[:, :4])
    assert negative.defining_relation == [(-1, frozenset(range(5)))]


def test_generator_can_define_a_middle_factor():
    d = fractional_factorial(list("ABCD"), [Generator(1, frozenset({0, 2, 3}))])  # B = ACD
    assert np.array_equal(d.matrix[:, 1], d.matrix[:, [0, 2, 3]].prod(axis=1))
    # Yates order of the basic factors A, C, D
    basic = d.matrix[:, [0, 2, 3]]
    assert np.array_equal(basic, full_factorial("ACD").matrix)


@pytest.mark.parametrize("generators, message", [
    (["D = AB", "E = AB"], "aliases two main effects"),
    (["D = A"], "two or more factors"),
    (["D = AB", "E = AD"], "basic factors only"),
    (["D = AB", "D = AC"], "generated at most once"),
])
def test_bad_generators_are_refused(generators, message):
    names = list("ABCDE")
    with pytest.raises(ValueError, match=message):
        fractional_factorial(names, [parse_generator(g, names) for g in generators])


@pytest.mark.parametrize("text", ["D AB", "D = AZ", "Q = AB", "D = AAB", "D = "])
def test_unparseable_generators_are_refused(text):
    with pytest.raises(ValueError):
        parse_generator(text, list("ABCDE"))


@pytest.mark.parametrize("res", [2, 6])
def test_impossible_resolution_is_refused(res):
    with pytest.raises(ValueError, match="resolution"):
        fraction_by_resolution(list("ABCDE"), res)


@pytest.mark.parametrize("k, runs", [(5, 8), (7, 8), (11, 12), (19, 20)])
def test_plackett_burman_is_orthogonal_and_balanced(k, runs):
    d = plackett_burman([f"x{i}" for i in range(k)])
    H = d.matrix
    assert H.shape == (runs, k) and set(np.unique(H)) == {-1.0, 1.0}
    assert np.array_equal(H.T @ H, runs * np.eye(k))
    assert d.resolution is None and d.describe() == f"Plackett-Burman, {runs} runs"


def test_run_plan_layout_with_replicates_center_points_and_blocks():
    d = fraction_by_resolution(list("ABC"), 3)
    plan = d.plan(replicates=3, center_points=2, blocks=True, randomize=True, seed=1)
    table = plan.table
    assert list(table.std_order) == list(range(1, 19))
    assert list(table.point) == [1, 2, 3, 4, 5, 6] * 3
    assert list(table.replicate) == [1] * 6 + [2] * 6 + [3] * 6
    assert list(table.block) == list(table.replicate)
    assert list(table.center_point) == [0, 0, 0, 0, 1, 1] * 3
    assert np.array_equal(table[["A_coded", "B_coded", "C_coded"]].to_numpy()[:4], d.matrix)
    assert (table.loc[table.center_point == 1, ["A_coded", "B_coded", "C_coded"]] == 0).all().all()
    assert sorted(table.run_order) == list(range(1, 19))
    for rep in (1, 2, 3):  # blocks run one after the other, randomized inside
        orders = table.run_order[table.replicate == rep]
        assert sorted(orders) == list(range(6 * rep - 5, 6 * rep + 1))
    assert plan.trainings == len(table) == 18
    assert plan.describe() == ("4 design points x 3 replicate(s) + 2 center point(s) per "
                               "replicate = 18 trainings")
    assert plan.order_text() == ("run order randomized with the study seed 1; each replicate "
                                 "is a block")


def test_run_order_is_a_seeded_permutation_over_all_runs():
    d = full_factorial("ABC")
    plan = lambda seed: d.plan(replicates=2, randomize=True, seed=seed).table  # noqa: E731
    a, b, c = plan(5), plan(5), plan(6)
    assert list(a.run_order) == list(b.run_order) != list(c.run_order)
    assert sorted(a.run_order) == list(range(1, 17))
    assert set(a.run_order[a.replicate == 1]) != set(range(1, 9))  # replicates interleave
    fixed = d.plan(replicates=2, seed=5)
    assert list(fixed.table.run_order) == list(fixed.table.std_order)
    assert fixed.describe() == "8 design points x 2 replicate(s) = 16 trainings"
    assert fixed.order_text() == "run order not randomized"


def test_every_interaction_column_is_a_product_of_main_columns():
    # an independent check of pyDOE's fracfact: brute force over all 2^5 rows of the full
    # factorial, keep those with ABCDE = +1, compare as sets of rows
    d = fraction_by_resolution(list("ABCDE"), 5)
    rows = {tuple(r) for r in itertools.product((-1, 1), repeat=5) if np.prod(r) == 1}
    assert {tuple(int(x) for x in r) for r in d.matrix} == rows
