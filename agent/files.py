"""The names of a training run's files, and what can be read from them without torch (so that
`doe status` and the runner's bookkeeping do not import it)."""

from __future__ import annotations

import re
from pathlib import Path

POLICY_FILE = "policy.pt"  # the QNetwork's state dict (agent.policy)
CONFIG_FILE = "config.yaml"  # the resolved TrainConfig beside it
LOG_FILE = "train_log.csv"  # the training log (agent.train)
# The checkpoints' format (agent.checkpoint) is in their names, checkpoints/step-<env
# steps>.f<format>.pt: a navdoe that writes another format starts afresh, not misreading them.
CHECKPOINT_FORMAT = 2  # 2: arrays stored as tensors, the packed head's 16 columns
CHECKPOINT_NAME = re.compile(rf"step-(\d+)\.f{CHECKPOINT_FORMAT}\.pt")


def checkpoint_dir(out_dir: str | Path) -> Path:
    """The folder of a run's checkpoints."""
    return Path(out_dir) / "checkpoints"


def checkpoint_path(out_dir: str | Path, step: int) -> Path:
    """The checkpoint file of ``out_dir`` at ``step``."""
    return checkpoint_dir(out_dir) / f"step-{step:012d}.f{CHECKPOINT_FORMAT}.pt"


def checkpoint_steps(out_dir: str | Path) -> set[int]:
    """Env steps of the checkpoints of this format present in ``out_dir``."""
    folder = checkpoint_dir(out_dir)
    if not folder.is_dir():
        return set()
    return {int(m.group(1)) for p in folder.iterdir() if (m := CHECKPOINT_NAME.fullmatch(p.name))}
