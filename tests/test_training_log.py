"""The training log's rolling figures and learning speed against hand-computed values, and its
state round trip."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from agent.training_log import COLUMNS, TrainingLog, learning_speed

NO_PARTS = np.zeros((2, 6))


def step(log: TrainingLog, ended: tuple[bool, bool], outcome=(0, 1), reward=(1.0, 2.0)) -> None:
    log.record_step(NO_PARTS, np.asarray(reward), np.asarray(ended), np.asarray(outcome))


def test_rolling_length_return_and_mean_q_by_hand():
    # two worlds: world 0 ends after 2 steps (a success) and again 4 steps later; world 1 ends
    # after 5 steps (a collision)
    log = TrainingLog(num_envs=2, window=2)
    for ended in [(False, False), (True, False), (False, False), (False, False),
                  (False, True), (True, False)]:
        step(log, ended)
    log.record_update(loss=1.0, mean_q=2.0)
    log.record_update(loss=3.0, mean_q=5.0)
    row = log.add_row(env_steps=12, epsilon=0.5, wall_time=1.0)
    assert list(row) == list(COLUMNS)
    assert row["episodes"] == 3
    # the window's last two episodes: world 1's 5 steps (return 10), world 0's 4 (return 4)
    assert row["mean_length"] == pytest.approx(4.5)
    assert row["mean_return"] == pytest.approx(7.0)
    assert row["success_rate"] == pytest.approx(50.0)
    assert row["collision_rate"] == pytest.approx(50.0)
    assert row["loss"] == pytest.approx(2.0) and row["mean_q"] == pytest.approx(3.5)
    empty = log.add_row(env_steps=14, epsilon=0.4, wall_time=2.0)
    assert np.isnan(empty["loss"]) and np.isnan(empty["mean_q"])  # no update since the last row
    assert empty["mean_length"] == pytest.approx(4.5)  # rolling: the same episodes


def test_state_round_trip_continues_the_same_rows():
    log = TrainingLog(num_envs=2, window=3)
    for ended in [(False, True), (False, False), (True, False)]:
        step(log, ended)
    log.record_update(0.5, 1.5)
    copy = TrainingLog(num_envs=2, window=3)
    copy.load_state(log.state())
    for target in (log, copy):
        step(target, (True, True))
        target.record_update(0.25, 2.5)
        target.add_row(env_steps=8, epsilon=0.1, wall_time=0.0)
    assert copy.rows == log.rows
    # episodes of 1 (world 1), 3 (world 0), then 1 (world 0) and 3 (world 1): the last three
    assert copy.rows[0]["mean_length"] == pytest.approx((3 + 1 + 3) / 3)


def test_learning_speed_by_hand():
    # rows every 100 steps; no episode had ended by the first (NaN: counted 0)
    log = pd.DataFrame({"env_steps": [100, 200, 300, 400],
                        "success_rate": [np.nan, 20.0, 60.0, 80.0]})
    area, steps = learning_speed(log, threshold=50)
    assert area == pytest.approx((0 + 20 + 60 + 80) * 100 / 400)
    assert steps == 300
    never, censored = learning_speed(log, threshold=90)
    assert never == area and censored == 400  # the budget: never reached
