"""Factorial terms: a main effect, an interaction or a word of a defining relation.

A term is the frozenset of its factors' indices in spec order: ``{0}`` is A, ``{2, 3}`` is C:D,
and the empty set is the mean (``I``). Designs (aliases, defining relations) and models (their
columns) share this one type and its two names: factor names joined by ``:`` (``a3:a4``, as in
the analysis files) and letters (``CD``, as in a defining relation).
"""

from __future__ import annotations

import itertools
import string
from collections.abc import Sequence

Term = frozenset[int]


def letter(index: int) -> str:
    """The letter of factor ``index`` (0 -> A)."""
    return string.ascii_uppercase[index]


def term_label(term: Term, factors: Sequence[str]) -> str:
    """Factor names joined with ':' in spec order (``a3:a4``)."""
    return ":".join(factors[i] for i in sorted(term))


def word_letters(term: Term) -> str:
    """``{0, 2, 3}`` -> ``"ACD"``; the empty term (the mean) is ``"I"``."""
    return "".join(letter(i) for i in sorted(term)) or "I"


def candidate_terms(k: int, max_order: int | None = None) -> list[Term]:
    """Every term of ``k`` factors up to ``max_order`` (default: k): by order, then spec order."""
    top = k if max_order is None else min(max_order, k)
    return [frozenset(c) for r in range(1, top + 1) for c in itertools.combinations(range(k), r)]
