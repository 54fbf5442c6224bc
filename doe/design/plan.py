"""The run plan of a design: its replicates, center points, blocks and run order.

A design gives its points for one replicate (``design.plan(...)`` builds the plan); the plan
repeats them ``replicates`` times, adds ``center_points`` center points to each replicate, and
draws the run order from the study seed (stream ``StudyStream.RUN_ORDER``), within each
replicate when each replicate is a block. It names itself in one sentence (``describe``) that
`doe plan` and the report print alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
import pandas as pd

from doe.design.seeding import StudyStream


class Points(Protocol):
    """What a plan needs of a design: its factors and its coded points of one replicate."""

    @property
    def factors(self) -> tuple[str, ...]: ...

    @property
    def matrix(self) -> np.ndarray: ...


@dataclass(frozen=True)
class RunPlan:
    """Every training run of ``design``: ``replicates`` copies of its points, each with
    ``center_points`` center points; the run order randomized from ``seed`` when ``randomize``."""

    design: Points
    replicates: int = 1
    center_points: int = 0
    blocks: bool = False
    randomize: bool = False
    seed: int = 0

    @property
    def points(self) -> int:
        """Design points of one replicate, without center points."""
        return self.design.matrix.shape[0]

    @property
    def trainings(self) -> int:
        """Number of runs in the plan."""
        return self.replicates * (self.points + self.center_points)

    @cached_property
    def table(self) -> pd.DataFrame:
        """One row per run, in standard order.

        Columns: ``std_order`` (replicate by replicate: its design points in the design's order,
        then its center points), ``run_order`` (a random permutation; within each replicate when
        ``blocks``, so that each replicate is one block run after the other), ``point`` (1-based
        index within a replicate), ``replicate`` (1-based), ``block``, ``center_point`` (1 for a
        center point, 0 for a design point) and ``<factor>_coded``.
        """
        design, replicates, center_points = self.design, self.replicates, self.center_points
        k = len(design.factors)
        one = np.vstack([design.matrix, np.zeros((center_points, k))])
        per_rep = one.shape[0]
        coded = np.tile(one, (replicates, 1))
        replicate = np.repeat(np.arange(1, replicates + 1), per_rep)
        table = pd.DataFrame({
            "std_order": np.arange(1, replicates * per_rep + 1),
            "point": np.tile(np.arange(1, per_rep + 1), replicates),
            "replicate": replicate,
            "block": replicate if self.blocks else 1,
            "center_point": np.tile(np.r_[np.zeros(self.points, int),
                                          np.ones(center_points, int)], replicates),
        })
        rng = np.random.default_rng(
            np.random.SeedSequence(self.seed, spawn_key=(int(StudyStream.RUN_ORDER),)))
        if not self.randomize:
            order = np.arange(len(table))
        elif self.blocks:
            order = np.concatenate([r * per_rep + rng.permutation(per_rep)
                                    for r in range(replicates)])
        else:
            order = rng.permutation(len(table))
        run_order = np.empty(len(table), dtype=int)
        run_order[order] = np.arange(1, len(table) + 1)
        table.insert(1, "run_order", run_order)
        for j, name in enumerate(design.factors):
            table[f"{name}_coded"] = coded[:, j].astype(int)
        return table

    def describe(self) -> str:
        """``16 design points x 2 replicate(s) + 2 center point(s) per replicate = 36 trainings``
        (the center points only where there are some)."""
        centers = (f" + {self.center_points} center point(s) per replicate"
                   if self.center_points else "")
        return (f"{self.points} design points x {self.replicates} replicate(s){centers} = "
                f"{self.trainings} trainings")

    def order_text(self) -> str:
        """``run order randomized with the study seed 7; each replicate is a block``."""
        order = (f"run order randomized with the study seed {self.seed}" if self.randomize
                 else "run order not randomized")
        return order + ("; each replicate is a block" if self.blocks else "")
