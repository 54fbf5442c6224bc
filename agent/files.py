"""The names of a training run's files, and what can be read from them without torch (so that
`doe status` and the runner's bookkeeping do not import it)."""

from __future__ import annotations

import re
from pathlib import Path

POLICY_FILE = "policy.pt"  # the QNetwork's state dict (agent.policy)
CONFIG_FILE = "config.yaml"  # the resolved TrainConfig beside it
LOG_FILE = "train_log.csv"  # the training log (agent.train)
CHECKPOINT_NAME = re.compile(r"step-(\d+)\.pt")  # checkpoints/step-<env steps>.pt


def checkpoint_dir(out_dir: str | Path) -> Path:
    """The folder of a run's checkpoints."""
    return Path(out_dir) / "checkpoints"


def checkpoint_steps(out_dir: str | Path) -> set[int]:
    """Env steps of the checkpoints present in ``out_dir``."""
    folder = checkpoint_dir(out_dir)
    if not folder.is_dir():
        return set()
    return {int(m.group(1)) for p in folder.iterdir() if (m := CHECKPOINT_NAME.fullmatch(p.name))}
