"""Probes: further evaluations of each trained agent (``probes:`` in a config) and the study
responses they give (``<name>_success_rate``, ...)."""

from __future__ import annotations

import zlib

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from doe_cli import TINY, handmade_study, run
from test_agent_train import tiny_config

from agent.config import resolve_config
from agent.evaluate import agent_policy, evaluate, evaluate_probes, probe_config
from agent.files import probe_figures
from agent.network import QNetwork
from agent.seeding import Stream, derive_seed
from doe.design.spec import StudySpec
from doe.run.estimate import (
    EVAL_EPISODES_PER_SECOND,
    NAVIGATED_EPISODES_PER_SECOND,
    training_seconds,
)
from doe.stats.dataset import load_dataset, read_csv
from doe.stats.verdict import read_predictions
from navdoe.errors import InputError


def test_a_probe_drives_with_the_map_planner_and_the_shield_unless_told_otherwise():
    default = resolve_config({"probes": {"maze": {"scenarios": ["E1-1"]}}}).probes["maze"]
    assert (default.nav.planner, default.nav.shield, default.episodes, default.repeats) == (
        "map", True, 100, 1)
    tuned = resolve_config({"probes": {"maze": {"scenarios": ["E1-1"],
                                                "nav": {"lookahead": 0.6}}}}).probes["maze"]
    assert (tuned.nav.planner, tuned.nav.shield, tuned.nav.lookahead) == ("map", True, 0.6)
    reactive = resolve_config({"probes": {"open": {"scenarios": ["test"],
                                                   "nav": {"planner": "none"}}}}).probes["open"]
    assert reactive.nav.planner == "none"
    assert resolve_config({}).probes == {}


@pytest.mark.parametrize("probes, key", [
    ({"Maze": {"scenarios": ["E1-1"]}}, "probes.Maze"),
    ({"maze_1": {"scenarios": ["E1-1"]}}, "probes.maze_1"),
    ({"maze": {"scenarios": []}}, "probes.maze.scenarios"),
    ({"maze": {"scenarios": ["E1-1"], "episodes": 0}}, "probes.maze.episodes"),
    ({"maze": {"scenarios": ["E1-1"], "nav": {"planner": "dwa"}}}, "probes.maze.nav.planner"),
    ({"maze": {"scenarios": ["E1-1"], "nav": {"lookahed": 1}}}, "probes.maze.nav.lookahed"),
])
def test_a_bad_probe_is_an_input_error_naming_its_key(probes, key):
    with pytest.raises(InputError) as err:
        resolve_config({"probes": probes}, source="base.yaml")
    assert err.value.key.startswith(key), err.value


def small_probes(**extra):
    probes = {"open": {"scenarios": ["test", "lab"], "episodes": 6, "repeats": 2,
                       "nav": {"planner": "none", "shield": False}},
              "maze": {"scenarios": ["E1-1"], "episodes": 4}}
    return tiny_config(**{"env.max_steps": 25, "seed": 11}, **extra), probes


def test_probe_rows_are_evaluations_on_their_own_streams_apart_from_each_other():
    config, probes = small_probes()
    torch.manual_seed(0)
    net = QNetwork(config.env.lidar.n_beams + 3, len(config.env.action_table()))
    both = config.model_copy(update={"probes": resolve_config({"probes": probes}).probes})
    table = evaluate_probes(net, both)
    assert list(table[["probe", "scenario", "repeat"]].itertuples(index=False, name=None)) == [
        ("open", "test", 0), ("open", "test", 1), ("open", "lab", 0), ("open", "lab", 1),
        ("maze", "E1-1", 0)]
    assert (table.successes + table.collisions + table.timeouts == table.episodes).all()
    # each row is the evaluation of its scenario with the probe's protocol and navigation, on
    # the stream (PROBE_ENV, crc32(name), scenario index, repeat) of the run's seed
    for (name, scenario), rows in table.groupby(["probe", "scenario"], sort=False):
        own = probe_config(both, both.probes[name])
        i = both.probes[name].scenarios.index(scenario)
        seeds = [derive_seed(11, Stream.PROBE_ENV, zlib.crc32(name.encode()), i, r)
                 for r in rows.repeat]
        alone = evaluate(agent_policy(net, own), own, scenario, seeds=seeds).repeats
        pd.testing.assert_frame_equal(rows.drop(columns=["probe", "scenario"])
                                      .reset_index(drop=True), alone)
    # a probe's results do not depend on the others beside it
    only = config.model_copy(update={"probes": resolve_config(
        {"probes": {"maze": probes["maze"]}}).probes})
    pd.testing.assert_frame_equal(evaluate_probes(net, only),
                                  table[table.probe == "maze"].reset_index(drop=True))


def test_probe_figures_pool_a_probes_scenarios_and_repeats():
    table = pd.DataFrame({
        "probe": ["maze", "maze", "open"], "scenario": ["E1-1", "E2-4", "test"],
        "repeat": [0, 0, 0], "episodes": [10, 30, 5], "successes": [7, 3, 5],
        "collisions": [1, 20, 0], "timeouts": [2, 7, 0], "spl": [0.5, 0.1, 0.8]})
    assert probe_figures(table) == pytest.approx({
        "maze_episodes": 40, "maze_successes": 10, "maze_collisions": 21, "maze_timeouts": 9,
        "maze_success_rate": 25.0, "maze_spl": 0.2,
        "open_episodes": 5, "open_successes": 5, "open_collisions": 0, "open_timeouts": 0,
        "open_success_rate": 100.0, "open_spl": 0.8})


def test_the_estimate_counts_a_probes_episodes_at_the_navigated_rate():
    config, probes = small_probes()
    plain = training_seconds(config)
    probed = training_seconds(config.model_copy(update={"probes": resolve_config(
        {"probes": probes}).probes}))
    assert probed[0] == plain[0]
    assert probed[1] - plain[1] == pytest.approx(
        2 * 2 * 6 / EVAL_EPISODES_PER_SECOND + 4 / NAVIGATED_EPISODES_PER_SECOND)


def probed_study(tmp_path, counts):
    """The hand-made tiny study with a probe ``maze`` whose counts per agent are ``counts(y)``
    (successes of 200 episodes) on each of the agent's rows of results.csv."""
    folder, agents = handmade_study(tmp_path)
    results = read_csv(folder / "results.csv")
    y = results.groupby(["std_order", "seed"]).success_rate.transform("mean")
    results["maze_episodes"] = 200
    results["maze_successes"] = counts(y).astype(int)
    results["maze_success_rate"] = 100 * results.maze_successes / 200
    results.to_csv(folder / "results.csv", index=False)
    return folder, agents


def test_a_probes_rate_is_analysed_by_the_binomial_glm_of_the_agents_counts(tmp_path):
    """The probe's counts are the agent's (not summed over its evaluation repeats): with the same
    counts as the evaluation's, the probe's response gets the same fit and intervals."""
    folder, agents = probed_study(tmp_path, lambda y: 2 * y)  # the evaluation: 2 x 100 episodes
    data = load_dataset(folder / "results.csv", StudySpec.load(folder / "study.yaml"),
                        response="maze_success_rate")
    assert data.trials.tolist() == [200] * len(agents)  # the agent's episodes, not 2 x 200
    assert sorted(data.successes) == sorted(2 * agents.y)
    code, out = run("analyze", folder)
    assert code == 0, out
    code, out = run("analyze", folder, "--response", "maze_success_rate", "--out",
                    tmp_path / "maze")
    assert code == 0, out
    main = read_predictions(folder / "analysis" / "prediction.csv")
    maze = read_predictions(tmp_path / "maze" / "analysis" / "prediction.csv",
                            "maze_success_rate")
    for point, p in main.items():
        q = maze[point]
        assert "binomial GLM" in q.method and q.response == "maze_success_rate"
        assert (q.fit, *q.ci, *q.pi) == pytest.approx((p.fit, *p.ci, *p.pi))
        assert 0 <= q.pi[0] <= q.pi[1] <= 100


@pytest.mark.parametrize("corrupt, key", [
    (lambda r: r.assign(maze_successes=r.maze_successes.where(r.index != 0, 250)),
     "maze_successes"),
    (lambda r: r.assign(maze_success_rate=r.maze_success_rate.where(r.index != 0, 99.0)),
     "maze_success_rate"),
    (lambda r: r.assign(maze_successes=r.maze_successes.where(
        r.index != 0, r.maze_successes + 1), maze_success_rate=r.maze_success_rate.where(
        r.index != 0, 100 * (r.maze_successes + 1) / 200)), "maze_successes"),
])
def test_bad_probe_counts_exit_2_naming_the_column(tmp_path, corrupt, key):
    folder, _ = probed_study(tmp_path, lambda y: 2 * y)
    results = read_csv(folder / "results.csv")
    corrupt(results).to_csv(folder / "results.csv", index=False)
    code, out = run("analyze", folder, "--response", "maze_success_rate", "--out",
                    tmp_path / "out")
    assert code == 2 and key in out, out
    assert not (tmp_path / "out").exists()


def test_a_study_with_a_probe_that_does_not_load_exits_2_naming_it(tmp_path):
    spec = {**TINY, "base": {**TINY["base"], "probes": {
        "maze": {"scenarios": ["E1-1", "E9-9"]}}}}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    code, out = run("plan", tmp_path / "s.yaml", "--out", tmp_path / "s")
    assert code == 2 and "base.probes.maze.scenarios.1" in out, out
    assert not (tmp_path / "s").exists()


def test_a_study_of_a_probes_rate_runs_analyses_and_confirms_it(tmp_path):
    spec = {**TINY, "base": {**TINY["base"], "env": {"max_steps": 30}, "probes": {
        "maze": {"scenarios": ["E1-1", "E2-4"], "episodes": 3}}},
        "analysis": {"response": "maze_success_rate"}}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    code, out = run("run", tmp_path / "s.yaml", "--out", tmp_path / "s", "--jobs", "1")
    assert code == 0, out
    assert "Predicted maze_success_rate at the recommended settings" in out
    results = read_csv(tmp_path / "s" / "results.csv")
    for (_, seed), rows in results.groupby(["std_order", "seed"]):
        job = next(p for p in (tmp_path / "s" / "jobs").iterdir()
                   if yaml.safe_load((p / "config.yaml").read_text())["seed"] == seed)
        probes = read_csv(job / "probes.csv")
        assert list(probes.scenario) == ["E1-1", "E2-4"] and (probes.episodes == 3).all()
        figures = probe_figures(probes)
        assert len(rows) == 2  # the evaluation's repeats, each with the agent's probe columns
        for column, value in figures.items():
            assert np.allclose(rows[column], value), column
    code, out = run("confirm", tmp_path / "s", "--seeds", "1")
    assert code == 0, out
    assert "maze_success_rate of the 1 confirmation agent" in " ".join(out.split())
    table = read_csv(tmp_path / "s" / "confirm.csv")
    assert "repeat" not in set(table.row)  # the probe's rate is the agent's, not per repeat
    agent = table[(table.row == "agent") & (table.point == "recommended")].iloc[0]
    probes = read_csv(tmp_path / "s" / "confirm" / "agent-1" / "probes.csv")
    assert (agent.maze_episodes, agent.maze_successes) == (6, probes.successes.sum())
    assert agent.maze_success_rate == pytest.approx(100 * probes.successes.sum() / 6)
