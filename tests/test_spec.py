"""The study spec: the shipped studies, the job list and its seeds, and errors as InputError.

Every invalid-spec case runs through the CLI in tests/test_cli_stats.py.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from doe.design.spec import StudySpec
from doe.run.jobs import job_config, study_jobs
from navdoe.errors import InputError

STUDIES = Path(__file__).resolve().parents[1] / "studies"
PAPER_LEVELS = {"a1": (0.01, 0.5), "a2": (1, 20), "a3": (0.01, 0.5), "a4": (1, 2), "a5": (0.1, 2)}


def spec_from(data: dict, name: str = "study.yaml") -> StudySpec:
    return StudySpec.from_yaml(yaml.safe_dump(data, sort_keys=False), source=name)


def small(**design) -> dict:
    return {"name": "t", "seed": 3,
            "factors": {"a": {"low": 1, "high": 3, "path": "reward.a2"},
                        "b": {"low": 0.1, "high": 0.3, "path": "reward.a3"}},
            "design": design}


def test_paper_1seed_is_the_original_full_factorial():
    spec = StudySpec.load(STUDIES / "paper-1seed.yaml")
    assert {n: (f.low, f.high) for n, f in spec.factors.items()} == PAPER_LEVELS
    assert {n: f.path for n, f in spec.factors.items()} == {n: f"reward.{n}" for n in PAPER_LEVELS}
    assert spec.two_level_design.kind == "full" and spec.trainings == 32
    cfg = spec.base_config
    assert (cfg.scenario.train, cfg.scenario.eval) == ("train", "test")
    assert (cfg.eval.repeats, cfg.eval.episodes) == (3, 1000)
    assert spec.evaluation_episodes == 32 * 3 * 1000
    assert "train" not in spec.base and "dqn" not in spec.base  # budgets stay at the defaults


def test_first_study_is_a_replicated_small_fraction_at_the_paper_levels():
    """Two seeds per point: the error term that finds a3 (one seed left Lenth's method with
    nothing at this budget)."""
    spec = StudySpec.load(STUDIES / "first.yaml")
    assert {n: (f.low, f.high) for n, f in spec.factors.items()} == PAPER_LEVELS
    design = spec.two_level_design
    assert design.kind == "fractional" and design.resolution == 3
    assert spec.design.replicates == 2 and spec.trainings == 16
    cfg = spec.base_config
    assert cfg.train.total_steps == 150_000 and (cfg.eval.repeats, cfg.eval.episodes) == (2, 200)
    assert spec.run.pack == 8 and cfg.scenario.eval == "test"


def test_the_default_study_replicates_the_original_in_blocks():
    paper = StudySpec.load(STUDIES / "paper.yaml")
    original = StudySpec.load(STUDIES / "paper-1seed.yaml")
    assert paper.factors == original.factors
    # the same training and evaluation; the default study also probes each agent in two mazes
    # under the navigator, and analyses that response
    probes = paper.base_config.probes
    assert {k: v for k, v in paper.base.items() if k != "probes"} == original.base
    assert list(probes) == ["maze"] and probes["maze"].scenarios == ["E1-1", "E2-4"]
    assert (probes["maze"].nav.planner, probes["maze"].nav.shield) == ("map", True)
    assert paper.analysis.response == "maze_success_rate" and original.analysis.response is None
    assert paper.design.replicates == 3 and paper.design.center_points == 2 and paper.design.blocks
    assert paper.trainings == (32 + 2) * 3
    table = paper.design_table()
    assert table.groupby("block").size().tolist() == [34, 34, 34]
    assert table.center_point.sum() == 6
    jobs = study_jobs(paper)
    assert len({job.seed for job in jobs}) == len(jobs)  # every training its own seed


def test_half_fraction_and_robust_studies():
    half = StudySpec.load(STUDIES / "paper-half.yaml")
    assert half.two_level_design.resolution == 5 and half.trainings == 16
    robust = StudySpec.load(STUDIES / "robust.yaml")
    assert robust.design.replicates == 3 and robust.design.center_points == 2
    assert robust.trainings == (16 + 2) * 3
    table = robust.design_table()
    assert list(table.columns[-2:]) == ["block", "center_point"]
    assert table.center_point.sum() == 6


def test_smoke_study_is_tiny():
    spec = StudySpec.load(STUDIES / "smoke.yaml")
    cfg = spec.base_config
    assert spec.trainings <= 8 and cfg.train.total_steps <= 5000
    assert cfg.eval.repeats * cfg.eval.episodes <= 100


def test_design_table_columns_and_actual_levels():
    spec = StudySpec.load(STUDIES / "paper-1seed.yaml")
    table = spec.design_table()
    names = list(PAPER_LEVELS)
    assert list(table.columns) == ["std_order", "run_order", *names, *(f"{n}_coded" for n in names)]
    for n, (low, high) in PAPER_LEVELS.items():
        expected = np.where(table[f"{n}_coded"] < 0, low, high)
        assert np.allclose(table[n], expected)
    assert list(table.std_order) == list(range(1, 33))
    assert sorted(table.run_order) == list(range(1, 33))
    assert list(table.run_order) != list(range(1, 33))  # randomized


def test_jobs_give_overrides_ids_and_independent_seeds():
    spec = StudySpec.load(STUDIES / "robust.yaml")
    jobs = study_jobs(spec)
    assert [j.run_order for j in jobs] == list(range(1, 55))
    assert len({j.job_id for j in jobs}) == 54 and len({j.seed for j in jobs}) == 54
    center = [j for j in jobs if j.center_point]
    assert len(center) == 6
    assert center[0].overrides == {"reward.a1": 0.255, "reward.a2": 10.5, "reward.a3": 0.255,
                                   "reward.a4": 1.5, "reward.a5": 1.05}
    job = next(j for j in jobs if j.std_order == 2)  # a1 high, a5 low (E = ABCD)
    assert job.overrides == {"reward.a1": 0.5, "reward.a2": 1, "reward.a3": 0.01,
                             "reward.a4": 1, "reward.a5": 0.1}
    cfg = job_config(spec, job)
    assert cfg.seed == job.seed and cfg.reward.weights() == (0.5, 1, 0.01, 1, 0.1)


def test_seeds_are_stable_when_the_study_grows():
    one = spec_from(small(replicates=1))
    three = spec_from(small(replicates=3, center_points=2))
    seeds_one = {j.job_id: j.seed for j in study_jobs(one)}
    seeds_three = {j.job_id: j.seed for j in study_jobs(three)}
    assert seeds_one.items() <= seeds_three.items()
    other = spec_from({**small(replicates=1), "seed": 4})
    assert {j.seed for j in study_jobs(other)}.isdisjoint(seeds_one.values())


def test_integer_config_keys_keep_integer_levels():
    data = small(center_points=1)
    data["factors"]["b"] = {"low": 16, "high": 32, "path": "train.num_envs"}
    spec = spec_from(data)
    center = next(j for j in study_jobs(spec) if j.center_point)
    assert center.overrides["train.num_envs"] == 24 and isinstance(center.levels["b"], int)
    assert job_config(spec, center).train.num_envs == 24


def test_write_plan_writes_design_and_a_copy_of_the_spec(tmp_path):
    from doe.run.folder import StudyFolder

    spec = StudySpec.load(STUDIES / "smoke.yaml")
    path = StudyFolder(tmp_path / "out").write_plan(spec)
    assert path == tmp_path / "out" / "design.csv"
    assert (tmp_path / "out" / "study.yaml").read_text() == (STUDIES / "smoke.yaml").read_text()
    copy = StudySpec.load(tmp_path / "out" / "study.yaml")
    assert copy.model_dump() == spec.model_dump()


def test_errors_name_file_key_and_expectation():
    data = small()
    data["factors"]["a"]["low"] = "abc"
    with pytest.raises(InputError) as err:
        spec_from(data, "x.yaml")
    assert (err.value.source, err.value.key) == ("x.yaml", "factors.a.low")
    assert "number" in err.value.expected and "'abc'" in err.value.expected
