"""Unicycle (differential-drive) kinematics, integrated exactly over one control period.

With constant speed ``v`` and turn rate ``w`` for ``dt`` seconds the robot follows a circular
arc; its displacement is the chord of that arc, of length ``v dt sinc(w dt / 2)``, in the
direction of the mean heading ``theta + w dt / 2``. This form is exact and has no special case
at ``w = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class ActionIncrements:
    """What each discrete action does in one period (arrays of shape (A,)).

    Attributes:
        chord: straight-line displacement (m), signed like ``v``.
        half_turn: heading change at mid-period, ``w dt / 2`` (rad).
        turn: heading change over the period, ``w dt`` (rad).
        arc: distance travelled along the arc, ``|v| dt`` (m).
    """

    chord: np.ndarray
    half_turn: np.ndarray
    turn: np.ndarray
    arc: np.ndarray


def increments(action_table: np.ndarray, dt: float) -> ActionIncrements:
    """Precompute the per-period motion of every action ``(v, w)`` of ``action_table`` (A, 2)."""
    table = np.asarray(action_table, dtype=np.float64).reshape(-1, 2)
    v, w = table[:, 0], table[:, 1]
    half = 0.5 * w * dt
    return ActionIncrements(
        chord=v * dt * np.sinc(half / np.pi),
        half_turn=half,
        turn=w * dt,
        arc=np.abs(v) * dt,
    )


def shield_motions(actions: ArrayLike) -> np.ndarray:
    """The collision shield's own motions (3, 2), steps A, A + 1 and A + 2 after the actions
    (A, 2) ``(v, w)``: the two turns in place ``(0, -w)`` then ``(0, w)`` at the largest turn rate
    ``w`` (which a disc robot can always make among static obstacles), and a straight back-up
    ``(-v, 0)`` at the slowest nonzero linear speed ``v`` (to give way to something coming)."""
    table = np.asarray(actions, dtype=np.float64).reshape(-1, 2)
    w = float(np.abs(table[:, 1]).max())
    speeds = np.abs(table[:, 0])
    v = float(speeds[speeds > 0].min()) if (speeds > 0).any() else 0.0
    return np.array([[0.0, -w], [0.0, w], [-v, 0.0]])


@register_jitable  # callable from numba kernels too (agent.baselines._plan)
def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return np.mod(theta + np.pi, 2.0 * np.pi) - np.pi


def step_pose(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose after driving at speed ``v`` and turn rate ``w`` for ``dt`` seconds (new arrays)."""
    inc = increments(
        np.stack([np.broadcast_to(v, np.shape(x)), np.broadcast_to(w, np.shape(x))], -1), dt
    )
    return advance(x, y, theta, inc, np.arange(inc.chord.size))


def advance(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray, inc: ActionIncrements, actions: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose after one period of ``actions`` (indices into ``inc``), per world."""
    mid = theta + inc.half_turn[actions]
    chord = inc.chord[actions]
    return x + chord * np.cos(mid), y + chord * np.sin(mid), wrap_angle(theta + inc.turn[actions])
