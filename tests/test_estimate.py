"""The wall-time estimate (doe/run/estimate.py) against hand computation and a brute-force
schedule."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from doe.design.spec import StudySpec
from doe.run import estimate
from doe.run.estimate import (
    pack_seconds,
    packs_of,
    schedule_seconds,
    spread_packs,
    study_seconds,
)
from doe.run.jobs import study_jobs

ROOT = Path(__file__).resolve().parents[1]


def test_pack_seconds_by_hand() -> None:
    jobs = [(100.0, 3.0), (80.0, 2.0), (100.0, 3.0)]
    assert pack_seconds(jobs, 0.35) == pytest.approx(100 + 0.35 * (100 + 80) + 8)
    assert pack_seconds(jobs, None) == pytest.approx(288)
    assert pack_seconds(jobs[:1], 0.35) == pytest.approx(103)
    assert pack_seconds([], 0.35) == 0.0


def _brute_force(packs: list[float], workers: int) -> float:
    """The dispatch rule written directly: each pack to the worker that is free first (the
    lowest-numbered on ties), without a heap."""
    ends = [0.0] * workers
    for seconds in packs:
        w = int(np.argmin(ends))
        ends[w] += seconds
    return max(ends)


def test_schedule_matches_a_simulation() -> None:
    assert schedule_seconds([5, 3, 3, 3], 2) == 8  # A: 5, B: 3 + 3, then A: 5 + 3
    assert schedule_seconds([5, 3, 3, 3], 1) == 14
    assert schedule_seconds([5, 3], 8) == 5
    assert schedule_seconds([], 2) == 0.0
    rng = np.random.default_rng(0)
    for n, workers in itertools.product((1, 2, 5, 13), (1, 2, 3, 16)):
        packs = list(rng.uniform(1, 100, n))
        assert schedule_seconds(packs, workers) == pytest.approx(_brute_force(packs, workers))


def test_packs_of_groups_consecutive_standard_order_by_key() -> None:
    # (name, key, std_order, run_order)
    items = [("a", 0, 1, 4), ("b", 1, 2, 1), ("c", 0, 3, 2), ("d", 0, 4, 3), ("e", 1, 5, 5)]
    packs = packs_of(items, 2, lambda i: i[1], lambda i: i[2], lambda i: i[3])
    names = [[i[0] for i in p] for p in packs]
    assert names == [["b", "e"], ["a", "c"], ["d"]]  # ordered by the run order of their first


def test_default_study_estimate_by_hand() -> None:
    """studies/paper.yaml: 102 trainings of 300k steps in 6 packs of 17 (all with the same
    settings) on 2 workers: 3 packs each; each agent evaluated and probed in 2 mazes."""
    spec = StudySpec.load(ROOT / "studies" / "paper.yaml")
    assert spec.run.pack == 17
    train = 300_000 / estimate.TRAIN_STEPS_PER_SECOND + estimate.JOB_OVERHEAD_SECONDS
    probe = 2 * 50 / estimate.NAVIGATED_EPISODES_PER_SECOND  # maze: E1-1 and E2-4, navigated
    ev = 3 * 1000 / estimate.EVAL_EPISODES_PER_SECOND + probe
    pack = train * (1 + 16 * estimate.PACK_AGENT_SHARE) + 17 * ev
    order = packs_of(study_jobs(spec), 17, lambda j: 0, lambda j: j.std_order,
                     lambda j: j.run_order)
    assert [len(p) for p in order] == [17] * 6
    fixed = estimate.START_SECONDS + estimate.ANALYSIS_SECONDS
    assert study_seconds(spec, 2) == pytest.approx(fixed + _brute_force([pack] * 6, 2))
    assert study_seconds(spec, 2) == pytest.approx(fixed + 3 * pack)
    assert study_seconds(spec, 1) == pytest.approx(fixed + 6 * pack)


def test_spread_packs_fills_idle_workers() -> None:
    assert spread_packs([list(range(6))], 2) == [[0, 1, 2], [3, 4, 5]]
    assert spread_packs([["a", "b"]], 4) == [["a"], ["b"]]  # never below one job a pack
    assert spread_packs([[1], [2], [3]], 2) == [[1], [2], [3]]  # enough packs already
    assert spread_packs([list(range(8)), [8]], 3) == [[0, 1, 2, 3], [4, 5, 6, 7], [8]]
    assert spread_packs([[1, 2]], -1) == [[1, 2]]  # -1: a cluster's workers, unknown
    assert spread_packs([], 2) == []
    jobs = [(100.0, 5.0)] * 6  # the split is what makes the estimate shorter on 2 workers
    whole = schedule_seconds([pack_seconds(jobs, 0.35)], 2)
    split = schedule_seconds([pack_seconds(p, 0.35) for p in spread_packs([jobs], 2)], 2)
    assert split == pytest.approx(100 * 1.7 + 15) and whole == pytest.approx(100 * 2.75 + 30)
