"""Blocks added to a planned study (`doe augment`, the spec's ``augment:`` list).

    augment:
      - {with: center, center_points: 4}            # a block of center runs (curvature)
      - {with: foldover, factors: [a1]}             # the factorial points with a1's sign flipped
      - {with: axial, alpha: rotatable, center_points: 2}   # axial points: a central composite

Each entry is one new block of the study, replicated as the design is (``design.replicates``),
with its own run order after the runs planned before it; points are numbered on, so the jobs of
the earlier blocks keep their ids and seeds and finished ones are reused.

A fold-over flips the signs of ``factors`` (default: all) in the study's factorial points
(pyDOE's ``fold``); the combined fraction's defining relation keeps the words of the original
one whose sign the fold does not change. Axial points go on the axes of ``factors`` (default:
all) at distance ``alpha`` (``doe.design.surface.axial_distance``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import pandas as pd
import pydoe
import yaml
from pydantic import ConfigDict, Field, NonNegativeInt, field_validator

from doe.design.factorial import SignedTerm, TwoLevelDesign, roman
from doe.design.surface import (
    ALPHA_RULES,
    AlphaRule,
    Portion,
    axial_distance,
    axial_points,
    center_runs,
)
from doe.design.terms import word_letters
from navdoe.config import StrictModel

AugmentKind = Literal["center", "foldover", "axial"]
AUGMENT_KINDS: tuple[str, ...] = get_args(AugmentKind)
DEFAULT_CENTER_RUNS = 4
MARKER = "# blocks added by `doe augment`, one after the other"


class Augment(StrictModel):
    """One block added to the study (see the module doc)."""

    model_config = StrictModel.model_config | ConfigDict(serialize_by_alias=True)

    kind: AugmentKind = Field(alias="with", description="center | foldover | axial")
    center_points: NonNegativeInt | None = Field(None, description="center runs of the block "
                                                 f"(center: default {DEFAULT_CENTER_RUNS}; "
                                                 "others: default 0)")
    alpha: AlphaRule | float | None = Field(None, description="axial only: rotatable (default), "
                                            "orthogonal, face or a distance")
    factors: list[str] | None = Field(None, description="foldover: the factors whose signs flip; "
                                      "axial: the factors with axial points (default: all)")

    @field_validator("alpha")
    @classmethod
    def _positive(cls, value: str | float | None) -> str | float | None:
        if isinstance(value, float) and not (np.isfinite(value) and value > 0):
            raise ValueError(f"{', '.join(ALPHA_RULES)} or a positive distance (got {value!r})")
        return value

    @property
    def centers(self) -> int:
        """Center runs of the block."""
        if self.center_points is not None:
            return self.center_points
        return DEFAULT_CENTER_RUNS if self.kind == "center" else 0

    def entry(self) -> dict[str, object]:
        """The entry as the spec's YAML holds it (unset keys left out)."""
        return self.model_dump(by_alias=True, exclude_none=True)


@dataclass(frozen=True)
class FoldedDesign(TwoLevelDesign):
    """A regular fraction combined with its fold-over(s): ``relation`` holds the words of the
    original relation that survive (``defining_relation``, resolution and aliases follow)."""

    relation: tuple[SignedTerm, ...] = ()

    @property
    def defining_relation(self) -> list[SignedTerm]:
        return list(self.relation)

    def describe(self) -> str:
        if self.kind == "plackett_burman":
            return f"Plackett-Burman folded over, {self.runs} runs"
        if not self.relation:
            return f"2^{len(self.factors)} full factorial ({self.runs} runs, folded over)"
        p = round(np.log2(2 ** len(self.factors) / self.runs))
        return (f"2^({len(self.factors)}-{p}) fraction folded over, resolution "
                f"{roman(self.resolution)}")


def factorial_points(runs: pd.DataFrame, factors: Sequence[str]) -> np.ndarray:
    """The study's factorial (+/-1) points of one replicate, in standard order."""
    coded = runs.loc[runs.replicate == 1, [f"{n}_coded" for n in factors]].to_numpy(float)
    return coded[np.all(np.abs(coded) == 1, axis=1)]


def combined_cube(base: TwoLevelDesign, runs: pd.DataFrame) -> TwoLevelDesign:
    """The study's factorial points as one design: ``base`` itself, or ``base`` and its
    fold-overs with the words of ``base``'s relation that stay constant on all of them."""
    cube = factorial_points(runs, base.factors)
    if len(cube) == base.runs:
        return base
    relation = []
    for _, word in base.defining_relation:
        column = cube[:, sorted(word)].prod(axis=1)
        if np.all(column == column[0]):
            relation.append((int(column[0]), word))
    return FoldedDesign(base.kind, base.factors, cube, relation=tuple(relation))


def main_effects_clear(cube: np.ndarray) -> bool:
    """Every main-effect column orthogonal to every two-factor interaction column."""
    k = cube.shape[1]
    return all(abs(cube[:, a] @ (cube[:, b] * cube[:, c])) < 1e-9
               for a in range(k) for b in range(k) for c in range(b + 1, k) if a not in (b, c))


def _indices(entry: Augment, factors: Sequence[str]) -> list[int]:
    names = entry.factors if entry.factors is not None else list(factors)
    unknown = [n for n in names if n not in factors]
    if unknown:
        raise ValueError(f"factors of the study ({', '.join(factors)}); {unknown[0]!r} is not one")
    if not names or len(set(names)) != len(names):
        raise ValueError(f"distinct factor names (got {names})")
    return [list(factors).index(n) for n in names]


def augment_portion(entry: Augment, base: TwoLevelDesign | None, runs: pd.DataFrame) -> Portion:
    """The points (one replicate) of the block ``entry`` adds to a study whose plan so far is
    ``runs``; ``base`` is its two-level design (None for a response-surface design).

    ValueError, saying what is expected, for a request the study cannot take: a factor not in
    it, ``alpha`` without axial points, a fold-over of a full factorial or of a
    response-surface design, axial points on a fraction that aliases main effects of the
    axial factors with two-factor interactions among them (resolution III), on a
    Plackett-Burman design or where there are axial points already.
    """
    factors = [c.removesuffix("_coded") for c in runs.columns if c.endswith("_coded")]
    k = len(factors)
    if entry.alpha is not None and entry.kind != "axial":
        raise ValueError(f"alpha only with axial points (got with: {entry.kind})")
    if entry.kind == "center":
        if entry.factors is not None:
            raise ValueError("no factors with center points (every factor is at its center)")
        if entry.centers == 0:
            raise ValueError("at least one center run")
        return Portion("center", center_runs(k, entry.centers))
    chosen = _indices(entry, factors)
    if base is None:
        raise ValueError(f"a two-level design to add {entry.kind} points to (this study's "
                         "design is a response-surface design already)")
    cube = combined_cube(base, runs)
    if entry.kind == "foldover":
        if base.kind == "full" or (base.kind == "fractional" and not cube.defining_relation):
            raise ValueError("a fraction to fold over (the factorial points form a full "
                             "factorial: no effect is aliased)")
        folded = pydoe.fold(cube.matrix, chosen)[len(cube.matrix):]
        return Portion("foldover", np.vstack([folded, center_runs(k, entry.centers)]))
    coded = runs[[f"{n}_coded" for n in factors]].to_numpy(float)
    if np.any(np.abs(coded) > 1 + 1e-12) or np.any((np.abs(coded) != 1).any(axis=1)
                                                  & (coded != 0).any(axis=1)):
        raise ValueError("a study without axial points (it has some already)")
    if base.kind == "plackett_burman":
        raise ValueError("a regular fraction of resolution IV or more (a Plackett-Burman "
                         "design aliases main effects partially with two-factor interactions; "
                         "fold it over first, then use a regular fraction)")
    short = [w for _, w in cube.defining_relation if w <= set(chosen) and len(w) <= 3]
    if short:
        raise ValueError(f"factorial points of resolution IV or more in the axial factors (I = "
                         f"{word_letters(short[0])}: the fraction is of resolution III there, "
                         "main effects are aliased with two-factor interactions; fold it over "
                         "first: `doe augment --with foldover`)")
    centers_so_far = int(np.all(coded[runs.replicate.to_numpy() == 1] == 0, axis=1).sum())
    alpha = axial_distance(entry.alpha if entry.alpha is not None else "rotatable",
                           len(chosen), cube.runs, centers_so_far, entry.centers)
    return Portion("axial", np.vstack([axial_points(k, chosen, alpha),
                                       center_runs(k, entry.centers)]))


def with_entry(text: str, entry: Augment) -> str:
    """The study YAML ``text`` with ``entry`` appended to its ``augment:`` list.

    The first entry appends an ``augment:`` list after a marker comment, and later ones append
    to it, so the file keeps its comments; a spec whose ``augment:`` list was written by hand
    elsewhere is written out again (without its comments).
    """
    item = "  - " + yaml.safe_dump(entry.entry(), default_flow_style=True, sort_keys=False).strip()
    data = yaml.safe_load(text) or {}
    head, marker, tail = text.partition(MARKER)
    if "augment" not in data:
        return f"{text.rstrip()}\n\n{MARKER}\naugment:\n{item}\n"
    if marker and set(yaml.safe_load(tail) or {}) == {"augment"} and text.endswith("\n"):
        return f"{text}{item}\n"
    data["augment"] = [*data["augment"], entry.entry()]
    return yaml.safe_dump(data, sort_keys=False)
