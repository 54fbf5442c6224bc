"""A study's TensorBoard runs: ``<study folder>/tensorboard/<run>/``, one per job.

A run is named after its job folder inside the study folder (``jobs/`` left out) and the job's
training seed: ``p003-r1-s<seed>`` for design point 3, replicate 1; ``tune/tpe/t0007-s<seed>``
for a tuning trial; ``confirm/agent-1-s<seed>`` for a confirmation agent. Each run holds the
job's training scalars and, once the job is done, its HParams record: the factor levels, point,
replicate and seed, with the job's responses (the means over its rows of results.csv) as
metrics, so TensorBoard's HParams view shows the design and its results.

    tensorboard --logdir runs/<study>/tensorboard
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

TENSORBOARD_DIR = "tensorboard"


@dataclass(frozen=True)
class TensorBoardRuns:
    """Where the jobs of the study in folder ``study`` keep their TensorBoard runs."""

    study: Path

    @property
    def root(self) -> Path:
        return self.study / TENSORBOARD_DIR

    def run_dir(self, out_dir: Path, seed: int) -> Path:
        """The run folder of the job in ``out_dir`` trained with ``seed``."""
        try:
            parts = out_dir.resolve().relative_to(self.study).parts
        except ValueError:  # a job folder outside the study's
            parts = (out_dir.name,)
        return self.root.joinpath(*[p for p in parts if p != "jobs"][:-1],
                                  f"{out_dir.name}-s{seed}")

    def record(self, out_dir: Path, job: dict[str, Any], results: dict[str, float]) -> None:
        """Write the HParams record of a finished job: its job.json content's levels, point,
        replicate and seed, with its ``results`` (``Trainer.responses``)."""
        from agent.tensorboard import write_hparams

        hparams = {**job["levels"], **{k: job[k] for k in ("point", "replicate", "seed")
                                       if k in job}}
        write_hparams(self.run_dir(out_dir, int(job["seed"])), hparams, results)
