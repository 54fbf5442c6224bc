"""A collision shield between a learned policy and the robot (what Nav2 calls a collision
monitor): of the discrete actions, the one the policy ranks highest among those whose arc, held
for ``horizon`` seconds, stays ``margin`` clear of every point of the current scan; where none
does, the same among the arcs held half as long (0.625 s at the defaults); where
none of those does either, a turn in place (``sim.kinematics.shield_motions``: indices A and
A + 1 of a step, which a disc robot can always make among static obstacles) toward the turn of
the policy's best action, or, if that one goes straight, toward the more open side of the scan.
With foresight, a robot that something moving would reach while it turned gives way instead:
the action or the straight back-up (index A + 2) that stays clearest. DWA (agent/baselines.py)
scores the same arcs (and, boxed in, takes the clearest).

:class:`ScanArcs` and :func:`shielded` work on any scan (ranges at their own angles: the robot's
real scanner, robot/decision.py); :class:`ArcCheck` and :class:`Shield` on the simulator's
observations (its beams at ``sim.lidar.beam_angles``). In the simulator the shield, like the
robot's, checks every sample of a real scanner (``nav.shield_beams``, 360 like the LDS-01's)
where the policy's 24 beams leave its arc less than :data:`DENSE_CHECK` clear: a corner between
two beams 15 degrees apart goes unseen by the policy's scan.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from nav.scan_motion import TRACK_RANGE, ScanMotion
from sim import kinematics
from sim.config import EnvConfig
from sim.lidar import beam_angles

SHIELD_MARGIN = 0.02  # m beyond the robot's radius an admissible arc keeps from every scan point
SHIELD_SAMPLES = 4  # points along each arc the shield checks
DENSE_CHECK = 0.1  # m: closer than this by the policy's beams, the simulator's shield rescans


class ScanArcs:
    """Every action's arc in the robot frame (``samples`` points over ``horizon`` seconds) for an
    action table ``actions`` ((v, w) pairs), and its clearance from the points of a scan whose
    ranges at or beyond ``range_max`` (and inf) return nothing."""

    def __init__(
        self,
        actions: Sequence[tuple[float, float]],
        radius: float,
        range_max: float,
        horizon: float,
        samples: int,
    ) -> None:
        self.radius, self.range_max = radius, range_max
        table = np.asarray(actions, dtype=np.float64)
        self.rates = table[:, 1]
        self.backup = len(table) + 2  # the step index of the back-up (sim.kinematics)
        times = horizon * np.arange(1, samples + 1) / samples
        back = kinematics.shield_motions(table)[2:]
        inc = [kinematics.increments(np.vstack([table, back]), t) for t in times]
        arc_x = np.stack([i.chord * np.cos(i.half_turn) for i in inc], 1)  # (A + 1, K)
        arc_y = np.stack([i.chord * np.sin(i.half_turn) for i in inc], 1)
        self.arc_x, self.arc_y = arc_x[:-1], arc_y[:-1]  # (A, K): the actions'
        self.back_x, self.back_y = arc_x[-1:], arc_y[-1:]  # (1, K): the back-up's
        self.stay_x, self.stay_y = np.zeros((1, samples)), np.zeros((1, samples))  # standing
        self.end_theta = inc[-1].turn[:-1]
        self.times = times  # (K,) s: when the robot reaches each sample

    def scan_clearance(
        self,
        ranges: np.ndarray,
        angles: np.ndarray,
        actions: np.ndarray | None = None,
        points: int | None = None,
        velocity: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N, A): the least distance (m) from each action's arc to a point of the scans
        ``ranges`` (N, P) (m) at ``angles`` (P,) (rad counterclockwise from straight ahead),
        less the robot's radius (inf where a scan returns nothing); with ``actions`` (N,), (N,)
        for those actions alone; with ``points``, over the arcs' first ``points`` samples alone
        (a shorter hold); with ``velocity`` (N, P, 2) (m/s, robot frame), against each point
        where it will be when the robot reaches each sample."""
        gap2 = self.sample_gap2(ranges, angles, actions, velocity)
        clearance = self.clearance_of(gap2, points)
        return clearance if actions is None else clearance[:, 0]

    def sample_gap2(
        self,
        ranges: np.ndarray,
        angles: np.ndarray,
        actions: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N, A, K) squared distance (m^2) from every sample of every action's arc (with
        ``actions`` (N,): of that action's, (N, 1, K)) to the nearest point of the scans (moved
        by ``velocity`` (N, P, 2) m/s to where it is at the sample's time, when given)."""
        n = len(ranges)
        if actions is None:
            which = np.broadcast_to(np.arange(len(self.rates)), (n, len(self.rates)))
        else:
            which = np.asarray(actions, dtype=np.intp).reshape(n, 1)
        return self._gap2(self.arc_x, self.arc_y, which, ranges, angles, velocity)

    def backup_clearance(
        self, ranges: np.ndarray, angles: np.ndarray, velocity: np.ndarray, points: int
    ) -> np.ndarray:
        """(N,) clearance (m) of the shield's back-up (step :attr:`backup`: straight back at the
        slowest speed), held for its first ``points`` samples, from the points of the scans
        moving at ``velocity`` (N, P, 2)."""
        which = np.zeros((len(ranges), 1), dtype=np.intp)
        gap2 = self._gap2(self.back_x, self.back_y, which, ranges, angles, velocity)
        return self.clearance_of(gap2, points)[:, 0]

    def _gap2(
        self,
        arc_x: np.ndarray,
        arc_y: np.ndarray,
        which: np.ndarray,
        ranges: np.ndarray,
        angles: np.ndarray,
        velocity: np.ndarray | None,
    ) -> np.ndarray:
        angles = np.asarray(angles, dtype=np.float64)
        return _nearest_gap2(
            arc_x, arc_y, np.ascontiguousarray(ranges, dtype=np.float64), np.cos(angles),
            np.sin(angles), self.range_max * 0.999, which,
            _STILL if velocity is None else np.ascontiguousarray(velocity, dtype=np.float64),
            self.times,
        )  # fmt: skip

    def stay_clearance(
        self, ranges: np.ndarray, angles: np.ndarray, velocity: np.ndarray, points: int
    ) -> np.ndarray:
        """(N,) clearance (m) of a robot that stays where it is (turning in place) from the
        points of the scans moving at ``velocity`` (N, P, 2), over the first ``points`` sample
        times."""
        which = np.zeros((len(ranges), 1), dtype=np.intp)
        gap2 = self._gap2(self.stay_x, self.stay_y, which, ranges, angles, velocity)
        return self.clearance_of(gap2, points)[:, 0]

    def clearance_of(self, gap2: np.ndarray, points: int | None = None) -> np.ndarray:
        """(N, A) clearance (m) of the arcs, held for their first ``points`` samples (default:
        all), from :meth:`sample_gap2`'s result."""
        return np.sqrt(gap2[..., :points].min(-1)) - self.radius

    def turn(self, scores: np.ndarray, ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """(N,) the turn in place to take where no arc is admissible: step index A (clockwise)
        or A + 1 (counterclockwise), toward the turn rate of the best of ``scores`` (N, A), or,
        where that is 0, toward the side (left: angles in (0, pi)) whose ranges of the scans
        ``ranges`` (N, P) at ``angles`` sum larger (misses at ``range_max``)."""
        rate = self.rates[np.asarray(scores).argmax(-1)]
        seen = np.minimum(np.nan_to_num(np.asarray(ranges, np.float64), posinf=self.range_max),
                          self.range_max)
        side = np.where(rate != 0, rate, seen @ np.sign(np.sin(angles)))
        return len(self.rates) + (side > 0).astype(np.intp)


_STILL = np.zeros((0, 0, 2))  # no velocities: the scan's points stand still


@njit(cache=True, nogil=True)
def _nearest_gap2(
    arc_x: np.ndarray,
    arc_y: np.ndarray,
    ranges: np.ndarray,
    cos_a: np.ndarray,
    sin_a: np.ndarray,
    hit_below: float,
    which: np.ndarray,
    velocity: np.ndarray,
    times: np.ndarray,
) -> np.ndarray:
    """(N, C, K): for scan n and arc ``which[n, c]`` (of ``arc_x``, ``arc_y`` (A, K), reached at
    ``times`` (K,)), the least squared distance from each arc sample to the points of the scan
    ``ranges`` (N, P) along ``cos_a``, ``sin_a`` (P,) that return (a range below ``hit_below``),
    each moved at ``velocity`` (N, P, 2) to where it is at that time (``velocity`` empty: the
    points stand still)."""
    n, p = ranges.shape
    c_count, k = which.shape[1], arc_x.shape[1]
    moving = velocity.shape[0] > 0
    out = np.empty((n, c_count, k))
    for i in range(n):
        for s in range(k):
            for c in range(c_count):
                ax, ay = arc_x[which[i, c], s], arc_y[which[i, c], s]
                best = np.inf
                for j in range(p):  # innermost over the points: the minimum stays in a register
                    r = ranges[i, j]
                    x, y = r * cos_a[j], r * sin_a[j]
                    if moving:
                        x, y = x + velocity[i, j, 0] * times[s], y + velocity[i, j, 1] * times[s]
                    dx, dy = ax - x, ay - y
                    d = dx * dx + dy * dy
                    best = d if r < hit_below and d < best else best
                out[i, c, s] = best
    return out


class ArcCheck(ScanArcs):
    """The arcs of ``config``'s actions against the scan of the simulator's observations."""

    def __init__(self, config: EnvConfig, horizon: float, samples: int) -> None:
        super().__init__(
            config.action_table(), config.robot.radius, config.lidar.range_max, horizon, samples
        )
        self.config = config
        self.beams = beam_angles(config.lidar.n_beams)

    def ranges(self, obs: np.ndarray) -> np.ndarray:
        """(N, n_beams): the beams' ranges (m) in observations ``obs`` (N, obs_dim)."""
        return obs[:, : self.config.lidar.n_beams].astype(np.float64) * self.range_max

    def clearance(self, obs: np.ndarray, actions: np.ndarray | None = None) -> np.ndarray:
        """:meth:`scan_clearance` of the scans in observations ``obs`` (N, obs_dim)."""
        return self.scan_clearance(self.ranges(obs), self.beams, actions)


def best_admissible(
    scores: np.ndarray, clearance: np.ndarray, margin: float, fallback: np.ndarray
) -> np.ndarray:
    """Actions (N,): the highest of ``scores`` (N, A) among the actions whose ``clearance``
    (N, A) exceeds ``margin``, or ``fallback`` (N,) where none does."""
    admissible = clearance > margin
    best = np.where(admissible, scores, -np.inf).argmax(-1)
    stuck = ~admissible.any(-1)
    best[stuck] = fallback[stuck]
    return best


def shielded(
    arcs: ScanArcs,
    scores: np.ndarray,
    ranges: np.ndarray,
    angles: np.ndarray,
    velocity: np.ndarray | None = None,
) -> np.ndarray:
    """Actions (N,), indices of a step: the best of ``scores`` (N, A) among the actions whose
    arc keeps :data:`SHIELD_MARGIN` from the scans ``ranges`` (N, P) at ``angles`` (P,), else
    the best among those whose arc held half as long does, else :meth:`ScanArcs.turn` (the
    other actions are checked only where the best one is not admissible).

    With ``velocity`` (N, P, 2) (m/s, robot frame: :class:`nav.scan_motion.ScanMotion`) the
    arcs are checked against where the points will be, and a robot that a moving point would
    reach within the hold while it turned in place takes, of all its actions and the back-up
    (:attr:`ScanArcs.backup`), the one that stays clearest for half the hold instead (where
    that is clearer than standing for the hold)."""
    best = scores.argmax(-1)
    clear = arcs.scan_clearance(ranges, angles, best, velocity=velocity)
    vetoed = np.flatnonzero(clear <= SHIELD_MARGIN)
    if len(vetoed):
        r, s = ranges[vetoed], scores[vetoed]
        v = None if velocity is None else velocity[vetoed]
        half = arcs.arc_x.shape[1] // 2
        gap2 = arcs.sample_gap2(r, angles, velocity=v)
        held, brief = arcs.clearance_of(gap2), arcs.clearance_of(gap2, half)
        turn = arcs.turn(s, r, angles)
        if v is not None:  # a moving point would reach a robot turning in place: the
            # action (or the back-up) that stays clearest, where it stays clearer than standing
            stay = arcs.stay_clearance(r, angles, v, arcs.arc_x.shape[1])
            escape = brief.argmax(-1)
            clearest = brief[np.arange(len(s)), escape]
            back = arcs.backup_clearance(r, angles, v, half)
            escape = np.where(back > clearest, arcs.backup, escape)
            away = (stay <= SHIELD_MARGIN) & (np.maximum(back, clearest) > stay)
            turn[away] = escape[away]
        fallback = best_admissible(s, brief, SHIELD_MARGIN, turn)
        best[vetoed] = best_admissible(s, held, SHIELD_MARGIN, fallback)
    return best


class Shield:
    """Masks the actions whose arc comes within :data:`SHIELD_MARGIN` of the scan: the
    observation's beams, and a scan of ``beams`` samples (``Worlds.dense_scan``) where those
    leave the policy's choice less than :data:`DENSE_CHECK` clear (``beams`` 0: the observation's
    beams alone).

    With ``foresight`` (and ``beams``) the dense scan is taken wherever the beams see something
    within :data:`nav.scan_motion.TRACK_RANGE`, and the arcs are checked against where its
    points will be (:class:`nav.scan_motion.ScanMotion`, from the scan of the step before):
    the shield then holds each world's last scan, and follows an evaluation's worlds through
    :meth:`keep`."""

    def __init__(
        self,
        config: EnvConfig,
        horizon: float,
        beams: int = 0,
        samples: int = SHIELD_SAMPLES,
        foresight: bool = False,
    ) -> None:
        self.arcs = ArcCheck(config, horizon, samples)
        self.beams = beams
        self.dense_angles = beam_angles(beams) if beams else None
        self.foresight = foresight and beams > 0
        self.motion: ScanMotion | None = None  # made for the worlds of the first call
        self.dt = config.dt

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone (their last scans)."""
        if self.motion is not None:
            self.motion.keep(rows)

    def choose(self, scores: np.ndarray, obs: np.ndarray, env: Any = None) -> np.ndarray:
        """Actions (N,), indices of a step: the policy's best admissible action for each row of
        ``scores`` (the dense scans come from ``env``, a simulator env, when given)."""
        ranges, angles = self.arcs.ranges(obs), self.arcs.beams
        if env is None or self.dense_angles is None:
            return shielded(self.arcs, scores, ranges, angles)
        best = scores.argmax(-1)
        near = self.arcs.scan_clearance(ranges, angles, best) <= DENSE_CHECK
        motion = None
        if self.foresight:
            if self.motion is None or len(self.motion.valid) != len(obs):
                self.motion = ScanMotion(len(obs), self.dense_angles, self.arcs.range_max, self.dt)
            motion = self.motion
            near |= ranges.min(-1) < TRACK_RANGE
            motion.forget(np.flatnonzero(~near | (env.episode_steps == 0)))
        idx = np.flatnonzero(near)
        if len(idx):
            dense = env.worlds.dense_scan(idx, self.beams)
            velocity = None if motion is None else motion.update(idx, env.robot_pose[idx], dense)
            best[idx] = shielded(self.arcs, scores[idx], dense, self.dense_angles, velocity)
        return best
