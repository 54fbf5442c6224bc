"""Two-level designs: full factorials, regular fractions and Plackett-Burman.

Every design matrix is coded -1/+1 with one row per design point in Yates standard order
(first factor fastest; for a fraction, Yates order of its basic factors), as Minitab and R FrF2
print them. pyDOE builds the matrices; ``pydoe.ff2n`` and ``pydoe.fracfact`` put the last factor
fastest, so their rows are re-sorted here.

A regular fraction carries its generators (``E = ABCD``), from which follow the defining
relation (``I = ABCDE``), the resolution (length of its shortest word) and the alias chains.
Factors are written as letters A, B, C, ... in spec order where a compact label is wanted. Like
R's FrF2, a design states its own defining relation and alias table (``relation_text``,
``alias_table``) and builds its own run plan (``plan``: replicates, center points, blocks and
run order; ``doe.design.plan.RunPlan``), so that the CLI and the report print them the same way.
"""

from __future__ import annotations

import itertools
import re
import string
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
import pandas as pd
import pydoe

from doe.design.plan import RunPlan
from doe.design.terms import Term, candidate_terms, letter, term_label, word_letters

DesignKind = Literal["full", "fractional", "plackett_burman"]
SignedTerm = tuple[int, Term]
"""A term with its sign in a defining relation or an alias chain (``-1`` for ``I = -ABCDE``)."""


def signed_letters(terms: Sequence[SignedTerm]) -> str:
    """``I = ABCDE``-style chain of signed terms as letters, joined by `` = ``."""
    return " = ".join(("-" if s < 0 else "") + word_letters(t) for s, t in terms)


def signed_labels(terms: Sequence[SignedTerm], factors: Sequence[str]) -> str:
    """A chain of signed terms named by factor names (``a1:a2 = -a3:a4``), joined by `` = ``."""
    return " = ".join(("-" if s < 0 else "") + term_label(t, factors) for s, t in terms)


@dataclass(frozen=True)
class Generator:
    """``factor = sign * product(word)``: a generated factor of a regular fraction."""

    factor: int
    word: Term
    sign: int = 1

    def letters(self) -> str:
        """``E = ABCD`` (or ``E = -ABCD``)."""
        return f"{letter(self.factor)} = {'-' if self.sign < 0 else ''}{word_letters(self.word)}"


def parse_generator(text: str, factors: Sequence[str]) -> Generator:
    """Parse ``"E = ABCD"``, ``"E=-ABCD"`` or ``"a5 = a1*a2*a3*a4"`` (names joined by * or :).

    Letters stand for the factors in spec order (A is the first). Raises ValueError when the text
    is not of that form or names an unknown factor.
    """
    factors = list(factors)
    k = len(factors)
    lhs, sep, rhs = text.partition("=")
    if not sep:
        raise ValueError(f"a generator such as 'E = ABCD' or 'a5 = a1*a2*a3*a4' (got {text!r})")
    lhs, rhs = lhs.strip(), rhs.strip().replace(" ", "")
    sign = -1 if rhs.startswith("-") else 1
    rhs = rhs.lstrip("+-")

    def index(token: str) -> int:
        if token in factors:
            return factors.index(token)
        if len(token) == 1 and token.upper() in string.ascii_uppercase[:k]:
            return string.ascii_uppercase.index(token.upper())
        raise ValueError(f"factor names or letters A..{letter(k - 1)} (got {token!r} in {text!r})")

    if re.search(r"[*:]", rhs):
        tokens = [t for t in re.split(r"[*:]", rhs) if t]
    elif rhs in factors:
        tokens = [rhs]
    else:
        tokens = list(rhs)
    if not tokens:
        raise ValueError(f"a product of factors after '=' (got {text!r})")
    indices = [index(t) for t in tokens]
    if len(set(indices)) != len(indices):
        raise ValueError(f"each factor at most once in a generator (got {text!r})")
    return Generator(index(lhs), frozenset(indices), sign)


def _yates_key(matrix: np.ndarray) -> np.ndarray:
    """Row keys that sort a +/-1 matrix into Yates order (first column fastest)."""
    bits = (matrix > 0).astype(np.int64)
    return bits @ (1 << np.arange(matrix.shape[1], dtype=np.int64))


@dataclass(frozen=True)
class TwoLevelDesign:
    """A two-level design: its coded points and, for a regular fraction, its generators."""

    kind: DesignKind
    factors: tuple[str, ...]
    matrix: np.ndarray = field(repr=False)
    generators: tuple[Generator, ...] = ()

    @property
    def runs(self) -> int:
        """Number of design points (one replicate, without center points)."""
        return self.matrix.shape[0]

    @property
    def basic(self) -> list[int]:
        """Indices of the factors that are not generated."""
        generated = {g.factor for g in self.generators}
        return [i for i in range(len(self.factors)) if i not in generated]

    @cached_property
    def defining_relation(self) -> list[SignedTerm]:
        """Every word of the defining relation (see ``defining_words``)."""
        return defining_words(self.generators)

    @property
    def resolution(self) -> int | None:
        """Length of the shortest defining word; None when there is none (full, Plackett-Burman)."""
        words = self.defining_relation
        return min(len(w) for _, w in words) if words else None

    def alias_chains(self, max_order: int = 3) -> list[list[SignedTerm]]:
        """Alias chains of a regular fraction, each effect up to ``max_order`` listed once.

        A chain starts with its lowest-order effect (sign +1) and holds the effects of order
        ``max_order`` or less aliased with it, with their signs (``A = -BD`` has sign -1).
        """
        seen: set[Term] = {w for _, w in self.defining_relation}  # aliased with the mean
        chains = []
        for effect in candidate_terms(len(self.factors), max_order):
            if effect in seen:
                continue
            chain = [(1, effect)]
            for sign, word in self.defining_relation:
                alias = effect ^ word
                if 0 < len(alias) <= max_order:
                    chain.append((sign, alias))
            chain.sort(key=lambda sw: (len(sw[1]), sorted(sw[1])))
            seen.update(w for _, w in chain)
            chains.append(chain)
        return chains

    def generators_text(self) -> str:
        """The generators in letters: ``D = AB, E = AC`` (empty unless a regular fraction)."""
        return ", ".join(g.letters() for g in self.generators)

    def relation_text(self) -> str:
        """The defining relation in letters: ``I = ABD = ACE = BCDE`` (``I`` when there is none)."""
        return signed_letters([(1, frozenset()), *self.defining_relation])

    def alias_table(self, max_order: int = 3) -> pd.DataFrame:
        """The alias chains (see ``alias_chains``) by factor names: columns ``effect``, ``aliases``.

        ``aliases`` holds the chain's other effects joined by `` = `` (empty when it has none).
        """
        rows = [{"effect": term_label(chain[0][1], self.factors),
                 "aliases": signed_labels(chain[1:], self.factors)}
                for chain in self.alias_chains(max_order)]
        return pd.DataFrame(rows, columns=["effect", "aliases"])

    def describe(self) -> str:
        """A one-line name: ``2^5 full factorial``, ``2^(5-1) fraction, resolution V``, ..."""
        k = len(self.factors)
        if self.kind == "full":
            return f"2^{k} full factorial"
        if self.kind == "fractional":
            return f"2^({k}-{len(self.generators)}) fraction, resolution {roman(self.resolution)}"
        return f"Plackett-Burman, {self.runs} runs"

    def plan(self, replicates: int = 1, center_points: int = 0, blocks: bool = False,
             randomize: bool = False, seed: int = 0) -> RunPlan:
        """Every training run: see ``RunPlan`` (the run order drawn from the study ``seed``)."""
        return RunPlan(self, replicates, center_points, blocks, randomize, seed)


def defining_words(generators: Sequence[Generator]) -> list[SignedTerm]:
    """Every word of the defining relation as (sign, word), shortest first.

    Generator ``E = ABCD`` gives the word ``I = ABCDE``; the relation holds every product of
    the generators' words.
    """
    base = [(g.sign, g.word | {g.factor}) for g in generators]
    words = []
    for r in range(1, len(base) + 1):
        for combo in itertools.combinations(base, r):
            sign, word = 1, frozenset[int]()
            for s, w in combo:
                sign, word = sign * s, word ^ w
            words.append((sign, word))
    return sorted(words, key=lambda sw: (len(sw[1]), sorted(sw[1])))


def roman(n: int | None) -> str:
    """Resolution as a Roman numeral (III, IV, V, ...)."""
    if n is None:
        return "-"
    numerals = [(10, "X"), (9, "IX"), (5, "V"), (4, "IV"), (1, "I")]
    out = ""
    for value, sym in numerals:
        while n >= value:
            out, n = out + sym, n - value
    return out


def full_factorial(factors: Sequence[str]) -> TwoLevelDesign:
    """The 2^k full factorial in Yates order."""
    matrix = pydoe.ff2n(len(factors))[:, ::-1]  # ff2n: last factor fastest
    return TwoLevelDesign("full", tuple(factors), np.ascontiguousarray(matrix))


def fractional_factorial(factors: Sequence[str], generators: Sequence[Generator]) -> TwoLevelDesign:
    """The regular 2^(k-p) fraction given by ``generators``, in Yates order of the basic factors.

    Raises ValueError when a generator reuses a generated factor, a factor is generated twice,
    a word has fewer than two factors, or two main effects would be aliased (resolution < III).
    """
    k = len(factors)
    generated = [g.factor for g in generators]
    if len(set(generated)) != len(generated):
        raise ValueError("each factor generated at most once")
    basic = [i for i in range(k) if i not in generated]
    if not basic:
        raise ValueError("at least one basic (not generated) factor")
    for g in generators:
        bad = sorted(g.word & set(generated))
        if bad:
            raise ValueError(f"{g.letters()}: a product of basic factors only "
                             f"({word_letters(frozenset(bad))} is generated)")
        if len(g.word) < 2:
            raise ValueError(f"{g.letters()}: a product of two or more factors "
                             "(one factor would alias two main effects)")
    short = next((w for _, w in defining_words(generators) if len(w) < 3), None)
    if short is not None:
        raise ValueError(f"generators that keep main effects apart (I = {word_letters(short)} "
                         "aliases two main effects)")
    # pydoe.fracfact wants the basic factors as letters a, b, c, ... in order.
    code = {f: string.ascii_lowercase[j] for j, f in enumerate(basic)}
    by_factor = {g.factor: g for g in generators}
    parts = []
    for i in range(k):
        gen = by_factor.get(i)
        parts.append(code[i] if gen is None else
                     ("-" if gen.sign < 0 else "") + "".join(code[f] for f in sorted(gen.word)))
    matrix = pydoe.fracfact(" ".join(parts))
    matrix = matrix[np.argsort(_yates_key(matrix[:, basic]), kind="stable")]
    return TwoLevelDesign("fractional", tuple(factors), matrix, tuple(generators))


def fraction_by_resolution(factors: Sequence[str], resolution: int) -> TwoLevelDesign:
    """The smallest regular fraction of at least ``resolution`` (pyDOE's minimum-run search).

    The generated factors are the last ones (``E = ABCD`` for five factors at resolution V).
    Raises ValueError when no fraction reaches ``resolution`` (it exceeds the number of factors).
    """
    k = len(factors)
    if resolution < 3:
        raise ValueError(f"a resolution of at least 3 (got {resolution})")
    if resolution > k:
        raise ValueError(f"a resolution of at most {k}: a fraction of {k} factors has a defining "
                         f"word of {k} letters at most (got {resolution}); use design type 'full'")
    matrix = pydoe.fracfact_by_res(k, resolution)
    n_basic = int(np.log2(matrix.shape[0]))
    basic = matrix[:, :n_basic]
    generators = []
    for j in range(n_basic, k):
        for r in range(2, n_basic + 1):
            match = next((c for c in itertools.combinations(range(n_basic), r)
                          if abs(basic[:, list(c)].prod(axis=1) @ matrix[:, j]) == matrix.shape[0]),
                         None)
            if match is not None:
                sign = int(np.sign(basic[:, list(match)].prod(axis=1) @ matrix[:, j]))
                generators.append(Generator(j, frozenset(match), sign))
                break
    return fractional_factorial(factors, generators)


def plackett_burman(factors: Sequence[str]) -> TwoLevelDesign:
    """pyDOE's Plackett-Burman design: the next multiple of 4 above k runs, in pyDOE's row order."""
    return TwoLevelDesign("plackett_burman", tuple(factors), pydoe.pbdesign(len(factors)))
