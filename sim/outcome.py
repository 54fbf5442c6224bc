"""How an episode ended: the one classification used by the simulator, the agent and the robot."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

OUTCOMES = ("success", "collision", "timeout")
"""Outcome names; an outcome code indexes this tuple."""

SUCCESS, COLLISION, TIMEOUT = range(len(OUTCOMES))


def outcome_codes(goal: npt.ArrayLike, collision: npt.ArrayLike) -> np.ndarray:
    """Outcome codes (index into OUTCOMES) of ended episodes from the ``goal`` and ``collision``
    flags of their last step: success (goal reached), collision, else timeout (step limit)."""
    goal, collision = np.asarray(goal, dtype=bool), np.asarray(collision, dtype=bool)
    return np.where(goal, SUCCESS, np.where(collision, COLLISION, TIMEOUT))


def outcome_name(goal: bool, collision: bool) -> str:
    """The name in OUTCOMES of one ended episode (see :func:`outcome_codes`)."""
    return OUTCOMES[int(outcome_codes(goal, collision))]
