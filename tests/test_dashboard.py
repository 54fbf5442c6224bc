"""optuna-dashboard on a `doe tune` storage: its HTTP API (a server on localhost, started and
stopped here) lists the study, its trials with their parameters, values and user attributes, and
the confirmation `doe compare` keeps."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pandas as pd
import pytest
import yaml
from doe_cli import TINY, run

from doe.run.folder import StudyFolder
from doe.run.tune import record_confirmation


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as response:
        return json.loads(response.read())


@pytest.fixture
def dashboard():
    """Start optuna-dashboard on a storage; yield its base URL; stop it."""
    procs = []

    def start(storage: Path) -> str:
        port = free_port()
        exe = shutil.which("optuna-dashboard", path=str(Path(sys.executable).parent))
        assert exe, "optuna-dashboard is installed with the dev extra"
        procs.append(subprocess.Popen([exe, f"sqlite:///{storage}", "--host", "127.0.0.1",
                                       "--port", str(port), "--quiet"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:
            try:
                get(base + "/api/studies")
                return base
            except OSError:
                assert procs[-1].poll() is None and time.monotonic() < deadline
                time.sleep(0.2)

    yield start
    for proc in procs:
        proc.terminate()
        proc.wait(timeout=30)


def attrs(items: list[dict]) -> dict[str, str]:
    return {a["key"]: a["value"] for a in items}


def test_dashboard_lists_the_tuning_and_its_trials(tmp_path, dashboard):
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(TINY, sort_keys=False))
    folder = tmp_path / "tiny"
    code, out = run("tune", tmp_path / "tiny.yaml", "--out", folder, "--sampler", "tpe",
                    "--trials", "2", "--batch", "2", "--jobs", "1")
    assert code == 0, out
    trials = pd.read_csv(folder / "tune/tpe/trials.csv")
    confirmation = {"confirmed_mean": 41.5, "ci_low": 30.0, "ci_high": 53.0, "agents": 3}
    record_confirmation(StudyFolder(folder), "tpe", confirmation)

    base = dashboard(folder / "tune/optuna.db")
    (summary,) = get(base + "/api/studies")["study_summaries"]
    assert summary["study_name"] == "tpe" and summary["directions"] == ["maximize"]
    assert json.loads(attrs(summary["user_attrs"])["confirmation"]) == confirmation
    study = get(f"{base}/api/studies/{summary['study_id']}?after=0")
    assert [t["number"] for t in study["trials"]] == [0, 1]
    for trial, row in zip(study["trials"], trials.itertuples()):
        assert trial["state"] == "Complete"
        assert trial["values"] == [pytest.approx(row.success_rate)]
        params = {p["name"]: float(p["param_external_value"]) for p in trial["params"]}
        assert params == pytest.approx({"a2": row.a2, "a3": row.a3, "a5": row.a5})
        user = attrs(trial["user_attrs"])
        assert user["job"] == str(folder / f"tune/tpe/jobs/t{row.number:04d}")
        assert int(user["seed"]) == row.seed
        assert float(user["success_rate"]) == pytest.approx(row.success_rate)
        assert {"train_success_rate", "mean_steps", "collisions"} <= set(user)
