"""`doe run` and `doe status` on a tiny study (4 trainings of about a second each).

The reference is one uninterrupted run on a 2-worker loky pool. Every other way of running the
study -- a Dask LocalCluster, one in-process worker with packs of two, runs killed with -9 or
interrupted with Ctrl-C and resumed, a failed job retried -- must give a byte-identical
results.csv; a job's evaluation must equal training that job alone with agent.train.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from doe_cli import run

import agent.train
from agent.files import checkpoint_path
from agent.train import train
from doe.design.spec import StudySpec
from doe.run.folder import StudyFolder
from doe.run.jobs import JobFolder, job_config, study_jobs
from doe.run.lock import job_lock, study_lock
from doe.run.runner import job_packs, plan_jobs

TINY = {
    "name": "tiny",
    "seed": 11,
    "factors": {"a2": {"low": 1, "high": 20, "path": "reward.a2"},
                "a3": {"low": 0.01, "high": 0.5, "path": "reward.a3"},
                "a5": {"low": 0.1, "high": 2, "path": "reward.a5"}},
    "design": {"type": "fractional", "generators": ["C = AB"]},
    "base": {"env": {"max_steps": 60},
             "dqn": {"learning_starts": 200, "buffer_size": 4000, "batch_size": 32,
                     "hidden": [16, 16]},
             "train": {"total_steps": 4000, "num_envs": 8, "checkpoint_every": 800,
                       "log_every": 400},
             "eval": {"episodes": 10, "repeats": 2}},
}
JOB_IDS = ["p001-r1", "p002-r1", "p003-r1", "p004-r1"]


def write_study(path: Path, **changes) -> Path:
    data = yaml.safe_load(yaml.safe_dump(TINY))
    for key, value in changes.items():  # "factors.a5.high" -> data["factors"]["a5"]["high"]
        *parents, last = key.split(".")
        node = data
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path




def _sigint_as_from_a_shell() -> None:
    """In the child before exec: SIGINT with its default action and not blocked, as a shell
    starts a command, whatever the test process left (an ignored or blocked SIGINT is
    inherited, and a `doe run` started so never sees the Ctrl-C: exit 0 after a full run)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def doe_process(*args) -> subprocess.Popen:
    """`doe ...` as its own process group (output to a file: killed workers keep pipes open)."""
    with open(Path(str(args[args.index("--out") + 1])).with_suffix(".log"), "a") as log:
        return subprocess.Popen([sys.executable, "-m", "doe.cli", *map(str, args)],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=_sigint_as_from_a_shell)


def results(folder: Path) -> bytes:
    return (folder / "results.csv").read_bytes()


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    return write_study(tmp_path_factory.mktemp("study") / "tiny.yaml")


@pytest.fixture(scope="module")
def reference(study, tmp_path_factory) -> Path:
    """The study run once, uninterrupted, on 2 loky workers, with its analysis."""
    folder = tmp_path_factory.mktemp("reference") / "tiny"
    code, out = run("run", study, "--out", folder, "--jobs", "2")
    assert code == 0, out
    return folder


def test_run_writes_plan_jobs_results_and_analysis(study, reference):
    table = pd.read_csv(reference / "results.csv")
    assert list(table.columns) == [
        "std_order", "run_order", "a2", "a3", "a5", "seed", "repeat", "episodes", "successes",
        "collisions", "timeouts", "success_rate", "wilson_low", "wilson_high",
        "mean_time_to_goal", "spl", "barn_score", "mean_min_clearance", "mean_smoothness",
        "mean_steps",
        "mean_path_length", "train_success_rate", "train_success_auc", "train_steps_to_learn",
        "learned_successes", "learned_episodes", "learned_success_rate"]
    spec = StudySpec.load(study)
    jobs = study_jobs(spec)
    assert list(table.run_order) == [j.run_order for j in jobs for _ in range(2)]
    assert list(table.repeat) == [0, 1] * 4
    design = pd.read_csv(reference / "design.csv").set_index("std_order")
    for row in table.itertuples():
        assert (row.a2, row.a3, row.a5) == tuple(design.loc[row.std_order, ["a2", "a3", "a5"]])
        assert row.successes + row.collisions + row.timeouts == row.episodes == 10
        assert row.success_rate == pytest.approx(100 * row.successes / row.episodes)
    for job in jobs:
        folder = reference / "jobs" / job.job_id
        evaluation = pd.read_csv(folder / "eval.csv")
        rows = table[table.std_order == job.std_order]
        assert list(rows.successes) == list(evaluation.successes)
        assert set(rows.seed) == {job.seed}
        assert (folder / "job.log").read_text().count("done in") == 1
        log = pd.read_csv(folder / "train_log.csv")
        learned = int(log.success_rate.iloc[-1] >= 50)  # analysis.learned_threshold's default
        assert (rows.learned_successes == learned).all() and (rows.learned_episodes == 1).all()
        assert (rows.learned_success_rate == 100 * learned).all()
        assert (rows.train_success_auc == rows.train_success_auc.iloc[0]).all()
    assert (reference / "analysis" / "effects.csv").is_file()
    assert (reference / "study.yaml").read_text() == study.read_text()


def test_a_job_equals_training_it_alone(study, reference, tmp_path):
    spec = StudySpec.load(study)
    job = study_jobs(spec)[0]
    train(job_config(spec, job), tmp_path)
    alone = (tmp_path / "eval.csv").read_bytes()
    assert alone == (reference / "jobs" / job.job_id / "eval.csv").read_bytes()


def test_dask_local_cluster_gives_identical_results(study, reference, tmp_path):
    code, out = run("run", study, "--out", tmp_path, "--backend", "dask", "--jobs", "2",
                    "--no-analyze")
    assert code == 0, out
    assert "local Dask cluster" in out
    assert results(tmp_path) == results(reference)


def test_packs_on_one_in_process_worker_give_identical_results(reference, tmp_path):
    packed = write_study(tmp_path / "packed.yaml", **{"run.pack": 2})
    code, out = run("run", packed, "--out", tmp_path / "out", "--jobs", "1", "--no-analyze")
    assert code == 0, out
    assert results(tmp_path / "out") == results(reference)
    packs = {tuple(JobFolder(tmp_path / "out" / "jobs" / j).state()["pack"]) for j in JOB_IDS}
    assert packs == {("p001-r1", "p002-r1"), ("p003-r1", "p004-r1")}  # consecutive std order


def test_packs_follow_standard_order_and_never_mix_dqn_settings(tmp_path):
    factors = {**TINY["factors"], "lr": {"low": 0.001, "high": 0.002, "path": "dqn.lr"}}
    spec = StudySpec.load(write_study(tmp_path / "s.yaml", factors=factors,
                                      design={"type": "full"}, **{"run.pack": 3}))
    packs = job_packs(spec, plan_jobs(spec, StudyFolder(tmp_path)))
    # std orders 1-8 have lr low, 9-16 lr high (the last factor changes slowest)
    assert sorted([p.job.std_order for p in pack] for pack in packs) == \
        [[1, 2, 3], [4, 5, 6], [7, 8], [9, 10, 11], [12, 13, 14], [15, 16]]
    firsts = [min(p.job.run_order for p in pack) for pack in packs]
    assert firsts == sorted(firsts)  # submitted in run order


def wrote(folder: Path, pattern: str, since: float) -> bool:
    """True when a file matching ``pattern`` was written in ``folder`` since ``since``."""
    for path in folder.glob(pattern):
        try:
            if path.stat().st_mtime >= since:
                return True
        except FileNotFoundError:  # an old checkpoint, just removed
            pass
    return False


def wait_for(proc: subprocess.Popen, pattern: str, folder: Path, timeout: float = 300) -> None:
    """Wait until ``proc`` writes a file matching ``pattern`` in ``folder``."""
    started, deadline = time.time(), time.monotonic() + timeout
    while not wrote(folder, pattern, started):
        assert proc.poll() is None, f"doe run ended before it wrote {pattern}"
        assert time.monotonic() < deadline, f"no {pattern} after {timeout} s"
        time.sleep(0.01)


def test_kill_9_and_ctrl_c_at_several_moments_then_rerun_gives_identical_results(
        study, reference, tmp_path):
    folder = tmp_path / "tiny"
    args = ("run", study, "--out", folder, "--jobs", "2", "--no-analyze")
    # in this order, each moment comes while untouched jobs are left
    moments = [("jobs/*/checkpoints/*.pt", "ctrl-c"),  # Ctrl-C in the terminal, mid-training
               ("jobs/*/checkpoints/*.pt", "parent"),  # kill -9 `doe run`; its workers live on
               ("jobs/*/state.json", "group")]  # a job is done: kill -9 the workers too
    started = []
    try:
        for pattern, how in moments:
            proc = doe_process(*args)
            started.append(proc)
            wait_for(proc, pattern, folder)
            if how == "ctrl-c":
                status = Path(f"/proc/{proc.pid}/status").read_text()
                masks = [line for line in status.splitlines() if line.startswith("Sig")]
                os.killpg(proc.pid, signal.SIGINT)
                code = proc.wait(timeout=60)
                assert code == 130, (code, masks, folder.with_suffix(".log").read_text())
            else:
                (os.kill if how == "parent" else os.killpg)(proc.pid, signal.SIGKILL)
                proc.wait(timeout=60)
            for path in folder.rglob("*.json"):  # nothing half-written (but temporary files)
                assert path.name.startswith(".") or path.read_text().strip().endswith("}")
            assert not (folder / "results.csv").exists()
        proc = doe_process(*args)  # the workers of killed runs may still be there
        started.append(proc)
        assert proc.wait(timeout=120) == 0, folder.with_suffix(".log").read_text()
    finally:
        for proc in started:  # the process groups this test started, if any process is left
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    assert results(folder) == results(reference)
    logs = "".join((folder / "jobs" / j / "job.log").read_text() for j in JOB_IDS)
    assert "resuming at step" in logs
    # no job was finished twice (a kill between a job's state.json and its log line leaves the
    # line out: the job is done, and the rerun does not train it again)
    assert logs.count("done in") <= 4
    assert not list((folder / "jobs").rglob(".*.tmp*"))  # temporary files of killed writers


def test_a_rerun_removes_what_killed_writers_left_in_finished_jobs_but_a_held_job(study,
                                                                                  reference,
                                                                                  tmp_path):
    folder = tmp_path / "tiny"
    shutil.copytree(reference, folder)
    left = [folder / "jobs" / j / ".job.log.x1y2.tmp.log" for j in JOB_IDS[:2]]
    for path in left:  # a kill -9 between a finished job's state.json and its log line
        path.write_text("partial")
    with job_lock(folder / "jobs" / JOB_IDS[1], lambda: None):  # still held by a live worker
        code, out = run("run", study, "--out", folder, "--jobs", "1", "--no-analyze")
    assert code == 0 and "Reusing 4 finished" in out, out
    assert [path.exists() for path in left] == [False, True]
    assert results(folder) == results(reference)


def test_second_run_on_a_locked_study_is_refused(study, tmp_path):
    with study_lock(tmp_path):  # an flock conflicts with any other open file, in-process too
        code, out = run("run", study, "--out", tmp_path)
    assert code == 2
    assert out.startswith(f"{tmp_path}: a study folder no other `doe run` is using "
                          f"(pid {os.getpid()} on ")
    assert not (tmp_path / "design.csv").exists() and not (tmp_path / "jobs").exists()


def test_failed_job_is_recorded_kept_and_retried(study, reference, tmp_path, monkeypatch):
    spec = StudySpec.load(study)
    bad_seed = next(j.seed for j in study_jobs(spec) if j.job_id == "p003-r1")
    real = agent.train.train_many

    def nan_loss(configs, *args, **kwargs):
        if any(c.seed == bad_seed for c in configs):
            raise FloatingPointError("TD loss is NaN at step 800")
        return real(configs, *args, **kwargs)

    monkeypatch.setattr(agent.train, "train_many", nan_loss)
    code, out = run("run", study, "--out", tmp_path, "--jobs", "1")
    assert code == 1
    assert "p003-r1: FloatingPointError: TD loss is NaN at step 800" in out
    assert "1 of 4 jobs failed" in out and "--retry-failed" in out
    folder = JobFolder(tmp_path / "jobs" / "p003-r1")
    assert folder.state()["state"] == "failed"
    assert "Traceback" in (folder.path / "error.txt").read_text()
    assert not (tmp_path / "results.csv").exists()
    code, out = run("status", tmp_path)
    assert code == 0 and "3 done, 0 running, 0 pending, 1 failed" in out

    monkeypatch.setattr(agent.train, "train_many", real)
    code, out = run("run", study, "--out", tmp_path, "--jobs", "1", "--no-analyze")
    assert code == 1 and "kept as failed" in out and "Reusing 3 finished" in out
    assert folder.state()["state"] == "failed"

    code, out = run("run", study, "--out", tmp_path, "--jobs", "1", "--no-analyze",
                    "--retry-failed")
    assert code == 0, out
    assert folder.state()["state"] == "done" and not (folder.path / "error.txt").exists()
    assert results(tmp_path) == results(reference)


def test_changed_spec_reruns_exactly_the_changed_jobs(reference, tmp_path):
    folder = tmp_path / "tiny"
    shutil.copytree(reference, folder)
    before = {j: JobFolder(folder / "jobs" / j).state()["finished"] for j in JOB_IDS}
    changed = write_study(tmp_path / "changed.yaml", **{"factors.a5.high": 1.5})
    code, out = run("run", changed, "--out", folder, "--jobs", "1", "--no-analyze")
    assert code == 0, out
    spec = StudySpec.load(changed)
    rerun = sorted(j.job_id for j in study_jobs(spec) if j.levels["a5"] == 1.5)
    assert len(rerun) == 2
    for job_id in rerun:
        assert f"{job_id}: config changed (reward.a5: 2.0 -> 1.5); rerunning it" in out
    after = {j: JobFolder(folder / "jobs" / j).state()["finished"] for j in JOB_IDS}
    assert sorted(j for j in JOB_IDS if after[j] != before[j]) == rerun
    new, old = pd.read_csv(folder / "results.csv"), pd.read_csv(reference / "results.csv")
    kept = ~new.a5.eq(1.5)
    assert new[kept].equals(old[kept])
    assert set(new[~kept].std_order) == set(old[old.a5 == 2].std_order)


def test_status_shows_every_state(study, reference, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "runs" / "tiny"  # the default folder of a STUDY.yaml named tiny
    shutil.copytree(reference, folder)
    jobs = {j: JobFolder(folder / "jobs" / j) for j in JOB_IDS}
    failed = jobs["p001-r1"]
    failed.write_failed(failed.state()["config_hash"], "FloatingPointError: NaN", "Traceback",
                        ["p001-r1"])
    (jobs["p002-r1"].path / "state.json").unlink()
    (jobs["p002-r1"].path / "checkpoints").mkdir()
    checkpoint_path(jobs["p002-r1"].path, 800).write_bytes(b"")
    (jobs["p003-r1"].path / "state.json").unlink()
    with study_lock(folder):
        jobs["p003-r1"].write_progress("train", 1600, 4000)
        code, out = run("status", folder)
    assert code == 0
    lines = {line.split()[1]: line for line in out.splitlines() if line.startswith("│ p0")}
    assert "failed" in lines["p001-r1"] and "FloatingPointError: NaN" in lines["p001-r1"]
    assert "pending" in lines["p002-r1"] and "resumes at step 800" in lines["p002-r1"]
    assert "running" in lines["p003-r1"] and "training 1,600/4,000" in lines["p003-r1"]
    assert "done" in lines["p004-r1"]
    assert "1 done, 1 running, 1 pending, 1 failed" in out and "`doe run` is running it" in out

    changed = write_study(tmp_path / "changed.yaml", **{"factors.a5.high": 1.5})
    code, out = run("status", changed)
    assert code == 0 and out.count("config changed: reruns") == 2


@pytest.mark.parametrize("flags, message", [
    (["--jobs", "0"], "--jobs: a positive number of worker processes (got 0)"),
    (["--backend", "spark"], "--backend: one of loky, dask (got 'spark')"),
    (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler: only with --backend dask"),
])
def test_bad_flags_exit_2_and_write_nothing(study, tmp_path, flags, message):
    code, out = run("run", study, "--out", tmp_path / "out", *flags)
    assert code == 2 and out.startswith(message)
    assert not (tmp_path / "out").exists()


def test_dask_backend_without_dask_is_a_clear_error(study, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    code, out = run("run", study, "--out", tmp_path / "out", "--backend", "dask")
    assert code == 2 and "pip install 'navdoe[dask]'" in out
    assert not (tmp_path / "out").exists()


def test_status_of_a_folder_without_a_study_is_refused(tmp_path):
    code, out = run("status", tmp_path)
    assert code == 2 and str(tmp_path) in out and "study.yaml" in out


def test_a_folder_of_another_study_is_refused(study, tmp_path):
    (tmp_path / "study.yaml").write_text("name: other\n")
    code, out = run("run", study, "--out", tmp_path)
    assert code == 2
    assert "study.yaml: name: a folder of study 'tiny' (it holds study 'other')" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.yaml"]


def test_status_of_a_finished_study_imports_no_torch(reference):
    # `doe status` reads job folders; torch (seconds to import) is for training alone
    check = (
        "import runpy, sys\n"
        f"sys.argv = ['doe', 'status', {str(reference)!r}]\n"
        "try:\n    runpy.run_module('doe.cli', run_name='__main__')\n"
        "except SystemExit as e:\n    assert not e.code, e.code\n"
        "assert 'torch' not in sys.modules, 'doe status imported torch'\n"
    )
    done = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "4 done" in done.stdout
