"""Checkpoint files of a training run: ``<out_dir>/checkpoints/step-<env steps>.f<format>.pt``.

A pack of agents writes one file per agent at the same step, then deletes older files, so the
newest step that every agent holds is always complete. Files are written atomically. Numpy arrays
are stored as tensors: ``torch.save`` writes a tensor's bytes as they are but pickles an array
(an agent's 23 MB replay buffer: 0.34 s against 0.074 s with the fsync, bench/bench_checkpoint.py).
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agent.files import CHECKPOINT_FORMAT, checkpoint_dir, checkpoint_path, checkpoint_steps
from navdoe.atomic import write_with

_ARRAY = "__ndarray__"  # the key of a stored array's tensor
_TORCH_DTYPES = {np.dtype(t) for t in (np.bool_, np.uint8, np.int8, np.int16, np.int32, np.int64,
                                       np.float16, np.float32, np.float64)}  # fmt: skip


def common_step(out_dirs: Sequence[str | Path]) -> int | None:
    """The newest step checkpointed in every one of ``out_dirs``, or None."""
    steps = set.intersection(*(checkpoint_steps(d) for d in out_dirs))
    return max(steps) if steps else None


def save_checkpoints(
    out_dirs: Sequence[str | Path], states: Sequence[dict[str, Any]], step: int
) -> None:
    """Write ``states[i]`` into ``out_dirs[i]`` at ``step``; then remove every older checkpoint."""
    for out_dir, state in zip(out_dirs, states):
        payload = {"format": CHECKPOINT_FORMAT, "step": step, **_stored(state)}
        write_with(
            checkpoint_path(out_dir, step),
            partial(torch.save, payload),
        )
    for out_dir in out_dirs:
        for old in checkpoint_steps(out_dir) - {step}:
            checkpoint_path(out_dir, old).unlink(missing_ok=True)


def load_checkpoint(out_dir: str | Path, step: int) -> dict[str, Any]:
    """The state saved by :func:`save_checkpoints` (a trusted file written by this program)."""
    path = checkpoint_path(out_dir, step)
    state = torch.load(path, weights_only=False)
    if state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path}: checkpoint format {state.get('format')} is not {CHECKPOINT_FORMAT}"
        )
    return _restored(state)


def _stored(obj: Any) -> Any:
    """``obj`` with every numpy array (in dicts, lists and tuples) as a tensor (see above)."""
    if isinstance(obj, np.ndarray) and obj.dtype in _TORCH_DTYPES:
        return {_ARRAY: torch.from_numpy(np.require(obj, requirements=["C", "W"]))}
    if isinstance(obj, dict):
        return {k: _stored(v) for k, v in obj.items()}
    if type(obj) in (list, tuple):
        return type(obj)(_stored(v) for v in obj)
    return obj


def _restored(obj: Any) -> Any:
    """The inverse of :func:`_stored`."""
    if isinstance(obj, dict):
        if obj.keys() == {_ARRAY}:
            return obj[_ARRAY].numpy()
        return {k: _restored(v) for k, v in obj.items()}
    if type(obj) in (list, tuple):
        return type(obj)(_restored(v) for v in obj)
    return obj



def remove_checkpoints(out_dir: str | Path) -> None:
    """Delete the checkpoint folder of ``out_dir``."""
    shutil.rmtree(checkpoint_dir(out_dir), ignore_errors=True)
