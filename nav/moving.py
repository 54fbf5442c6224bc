"""Which returns of a scan belong to something that moves, for the online map.

A disc walking across a room leaves, in an evidence map, a trail of cells hit while it passed:
few beams pass through them again, so they stay occupied and can seal a room off from the plan
(E2-4: the walker of room 1 crosses the way to its door). The map should hold a moving obstacle
where it is now and nowhere else. Each scan is tracked against the scan of :data:`LAG` control
periods before with :class:`nav.scan_motion.ScanMotion` (nearest-point matches, segment
medians; points within ``reach`` metres): a return whose segment moved is a moving one. Two
periods apart the slowest walkers (3 cm/s, 0.5 s period) move 3 cm, three times the LiDAR's
noise: one period apart they are found about half as often (bench/bench_moving.py).
"""

from __future__ import annotations

import numpy as np

from nav.scan_motion import ScanMotion

LAG = 2  # control periods between the two scans compared


class MovingReturns:
    """For N worlds' scans at ``angles`` (rad, robot frame; ``range_max`` returns nothing):
    :meth:`flags` says which returns within ``reach`` (m) moved since the world's scan ``lag``
    calls before (none of the world's first ``lag`` scans after :meth:`forget`)."""

    def __init__(
        self, num_worlds: int, angles: np.ndarray, range_max: float, reach: float, lag: int = LAG
    ) -> None:
        # one tracker per phase: the tracker of call t last saw the scans of call t - lag (the
        # velocities are per lag calls; only whether a point moved is used)
        self.trackers = [
            ScanMotion(num_worlds, angles, range_max, float(lag), reach) for _ in range(lag)
        ]
        self.calls = 0

    def forget(self, rows: np.ndarray) -> None:
        """Worlds ``rows`` start afresh (a new episode)."""
        for tracker in self.trackers:
            tracker.forget(rows)

    def keep(self, rows: np.ndarray) -> None:
        """Go on with worlds ``rows`` alone."""
        for tracker in self.trackers:
            tracker.keep(rows)

    def flags(self, rows: np.ndarray, pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """(k, P) bool: which returns of the scans ``ranges`` (k, P) taken at odometry poses
        ``pose`` (k, 3) in worlds ``rows`` moved; the scans are kept for the call ``lag`` calls
        on."""
        tracker = self.trackers[self.calls % len(self.trackers)]
        self.calls += 1
        return tracker.moved(rows, pose, ranges)

    def get_state(self) -> dict[str, np.ndarray]:
        """Copies of the kept scans and the call count (for a checkpoint)."""
        state = {"calls": np.array(self.calls)}
        for i, tracker in enumerate(self.trackers):
            state |= {f"{k}{i}": getattr(tracker, k).copy() for k in ScanMotion.STATE}
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore :meth:`get_state`'s arrays."""
        self.calls = int(state["calls"])
        for i, tracker in enumerate(self.trackers):
            for k in ScanMotion.STATE:
                getattr(tracker, k)[...] = state[f"{k}{i}"]
