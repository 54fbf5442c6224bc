"""TensorBoard event files of a training (opt-in; the ``tensorboard`` extra).

Each run folder holds two kinds of event file, written with torch's ``SummaryWriter``:

    events.out.tfevents.*           train_log.csv's rows as they are logged: tag ``train/<column>``
                                    at step ``env_steps`` for every other column
    events.out.tfevents.*.hparams   the HParams plugin's record of the job (its factor levels,
                                    seed, ...) with its final responses as ``result/<name>``

A training resumed at step S purges the events after S that the interrupted run had written, so
the scalars always equal train_log.csv's rows; one started afresh removes the old files.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from agent.training_log import COLUMNS
from navdoe.errors import InputError

if TYPE_CHECKING:
    from torch.utils.tensorboard import SummaryWriter

STEP_COLUMN = "env_steps"
SCALAR_TAGS = {column: f"train/{column}" for column in COLUMNS if column != STEP_COLUMN}
RESULT_PREFIX = "result/"
HPARAMS_SUFFIX = ".hparams"
EVENTS_GLOB = "events.out.tfevents.*"


def require_tensorboard(source: str | Path, key: str | None) -> None:
    """InputError naming ``source`` and ``key`` when the tensorboard package is missing."""
    if importlib.util.find_spec("tensorboard") is None:
        raise InputError(source, key, "the tensorboard package for TensorBoard logging: "
                         "pip install 'navdoe[tensorboard]' (or turn it off)")


def _writer(log_dir: Path, purge_step: int | None = None, suffix: str = "") -> SummaryWriter:
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(log_dir), purge_step=purge_step, filename_suffix=suffix)


class ScalarLog:
    """One agent's training scalars in ``log_dir``; ``resume_step`` the step its training
    resumes at (0: afresh)."""

    def __init__(self, log_dir: Path, resume_step: int) -> None:
        log_dir.mkdir(parents=True, exist_ok=True)
        if not resume_step:
            for old in log_dir.glob(EVENTS_GLOB):
                if not old.name.endswith(HPARAMS_SUFFIX):
                    old.unlink()
        # rows up to the checkpoint's step are in its state (and in the old files); later ones
        # are logged again
        self.writer = _writer(log_dir, purge_step=resume_step + 1 if resume_step else None)

    def add_row(self, row: Mapping[str, float]) -> None:
        """Write one row of the training log at its step, and flush it for a live TensorBoard."""
        step = int(row[STEP_COLUMN])
        for column, tag in SCALAR_TAGS.items():
            self.writer.add_scalar(tag, float(row[column]), step)
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def write_hparams(log_dir: Path, hparams: Mapping[str, float | int | str],
                  results: Mapping[str, float]) -> None:
    """The HParams plugin's record of one run: its ``hparams`` and final ``results`` (scalars
    ``result/<name>``, the run's metrics in TensorBoard's HParams view); replaces an earlier
    record of the run."""
    from torch.utils.tensorboard.summary import hparams as hparams_summary

    log_dir.mkdir(parents=True, exist_ok=True)
    for old in log_dir.glob(EVENTS_GLOB + HPARAMS_SUFFIX):
        old.unlink()
    metrics = {RESULT_PREFIX + k: float(v) for k, v in results.items() if math.isfinite(v)}
    writer = _writer(log_dir, suffix=HPARAMS_SUFFIX)
    assert writer.file_writer is not None  # made by SummaryWriter's constructor
    for summary in hparams_summary(dict(hparams), metrics):
        writer.file_writer.add_summary(summary)
    for tag, value in metrics.items():
        writer.add_scalar(tag, value, 0)
    writer.close()
