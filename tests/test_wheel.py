"""navdoe installed from its wheel works outside the checkout: the wheel holds every file of the
packages, and its `doe` plans, runs and reports a (tiny) copy of studies/first.yaml and exports a
policy in a fresh virtual environment, with its working folder elsewhere and the checkout off
sys.path.

The wheel is built from a copy of the checkout (what `pip install .` builds from a clone) with the
interpreter's own setuptools and no network. The new environment holds navdoe alone: its
dependencies (torch and the rest, too large to install again) come from this interpreter's
site-packages, named in a .pth file. Python puts the directories a .pth file lists on sys.path but
does not process the .pth files inside them, so the checkout's editable hook stays inert and the
checkout stays off sys.path (checked below).
"""

from __future__ import annotations

import copy
import importlib.util
import json
import os
import shutil
import site
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from doe_cli import TINY

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("navdoe", "sim", "nav", "agent", "robot", "doe")
# build files that never ship (and those a build or a run leaves in the checkout)
IGNORED_PARTS = {".git", ".venv", "runs", "build", "__pycache__", ".pytest_cache", ".mypy_cache",
                 ".ruff_cache"}
TIMEOUT = 600  # s, for any one command

MISSING = [m for m in ("pip", "setuptools", "wheel", "venv") if importlib.util.find_spec(m) is None]
pytestmark = pytest.mark.skipif(
    bool(MISSING) or not (ROOT / "pyproject.toml").is_file(),
    reason=f"needs the checkout and an interpreter with pip, setuptools and wheel to build and "
    f"install the wheel without the network ({sys.executable} lacks {', '.join(MISSING)})",
)


def checkout_files() -> list[str]:
    """The checkout's files, relative to it: what git tracks or would (not what it ignores), or,
    without git, every file outside the build and cache folders."""
    if (ROOT / ".git").exists() and shutil.which("git"):
        done = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard",
                               "-z"], capture_output=True, text=True, check=True)
        names = [n for n in done.stdout.split("\0") if n]
    else:
        names = [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*") if p.is_file()]
    return sorted(n for n in names if (ROOT / n).is_file()
                  and not IGNORED_PARTS & set(Path(n).parts) and not n.endswith((".pyc",
                                                                                ".egg-info")))


def call(*args: str | Path, cwd: Path, env: dict[str, str] | None = None) -> str:
    """Run a command; its stdout, or a failure that shows its output."""
    done = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)
    assert done.returncode == 0, (f"{' '.join(map(str, args))} exited {done.returncode}\n"
                                  f"stdout:\n{done.stdout[-4000:]}\nstderr:\n{done.stderr[-4000:]}")
    return done.stdout


def clean_env() -> dict[str, str]:
    """This process's environment without what would put the checkout (or anything else) on the
    new interpreter's path; a wide terminal, so that names are not wrapped."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")}
    return {**env, "COLUMNS": "200", "PYTHONNOUSERSITE": "1"}


class Installed:
    """The wheel and the virtual environment it is installed in."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        source = tmp / "source"
        for name in checkout_files():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
        dist = tmp / "dist"
        call(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
             "--no-index", "--disable-pip-version-check", "--quiet", "-w", dist, source, cwd=tmp)
        (self.wheel,) = dist.glob("navdoe-*.whl")
        # a folder under git, as a project whose .venv holds navdoe: its commit is not navdoe's
        project = tmp / "project"
        project.mkdir()
        self.git_project = shutil.which("git") is not None
        if self.git_project:
            call("git", "init", "-q", cwd=project)
            call("git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q",
                 "--allow-empty", "-m", "a project", cwd=project)
        self.venv = project / ".venv"
        call(sys.executable, "-m", "venv", "--without-pip", self.venv, cwd=tmp)
        self.python = self.venv / "bin" / "python"
        self.doe = self.venv / "bin" / "doe"
        # pip runs in the new interpreter before the .pth exists: it sees no navdoe installed
        call(sys.executable, "-m", "pip", "--python", self.python, "install", "--no-deps",
             "--no-index", "--disable-pip-version-check", "--quiet", self.wheel, cwd=tmp)
        purelib = call(self.python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))",
                       cwd=tmp, env=clean_env()).strip()
        self.site_packages = Path(purelib)
        self.dependencies = [Path(p) for p in site.getsitepackages()]
        (self.site_packages / "navdoe-test-dependencies.pth").write_text(
            "".join(f"{p}\n" for p in self.dependencies), encoding="utf-8")
        self.work = tmp / "work"
        self.work.mkdir()

    def run(self, *args: str | Path) -> str:
        """Run a command in the working folder with the cleaned environment."""
        return call(*args, cwd=self.work, env=clean_env())


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    tmp = tmp_path_factory.mktemp("wheel")
    assert not tmp.resolve().is_relative_to(ROOT)
    return Installed(tmp)


def test_the_wheel_holds_every_file_of_the_packages(installed):
    """Every file of the six packages in the checkout (modules, scenarios, any data added later)
    is in the wheel; a package-data pattern that misses one fails here."""
    with zipfile.ZipFile(installed.wheel) as whl:
        shipped = set(whl.namelist())
    package_files = [n for n in checkout_files() if n.split("/")[0] in PACKAGES]
    assert len(package_files) > 100 and any(n.startswith("sim/scenarios/") for n in package_files)
    missing = [n for n in package_files if n not in shipped]
    assert not missing, f"not in {installed.wheel.name}: {missing}"


IMPORT_ALL = """
import importlib, json, pkgutil, sys
files = {}
for top in sys.argv[1:]:
    package = importlib.import_module(top)
    files[top] = package.__file__
    for info in pkgutil.walk_packages(package.__path__, top + "."):
        if not info.name.endswith(".__main__"):  # that one runs the CLI
            files[info.name] = importlib.import_module(info.name).__file__
print(json.dumps({"files": files, "path": sys.path}))
"""


def test_the_packages_import_from_the_new_environment_alone(installed):
    """Every module imports in the new interpreter, from its site-packages; the checkout is not
    on sys.path (only the dependencies' site-packages, which lie inside it here)."""
    out = json.loads(installed.run(installed.python, "-c", IMPORT_ALL, *PACKAGES))
    files = {name: Path(f).resolve() for name, f in out["files"].items()}
    assert len(files) > 100
    elsewhere = {n: f for n, f in files.items()
                 if not f.is_relative_to(installed.site_packages.resolve())}
    assert not elsewhere, f"modules not from the new environment: {elsewhere}"
    path = [Path(p).resolve() for p in out["path"] if p]
    allowed = {p.resolve() for p in installed.dependencies}
    inside = [p for p in path if p.is_relative_to(ROOT) and p not in allowed]
    assert not inside, f"the checkout on the new interpreter's sys.path: {inside}"
    assert ROOT not in path


def tiny_first(installed: Installed) -> Path:
    """studies/first.yaml copied into the working folder, with the tiny study's budgets (1000
    steps, 2 x 10 evaluation episodes) and its 8 trainings in one pack."""
    spec: dict[str, Any] = yaml.safe_load((ROOT / "studies" / "first.yaml").read_text("utf-8"))
    spec["base"].update(copy.deepcopy({k: TINY["base"][k] for k in ("dqn", "train", "eval")}))
    spec["run"] = {"pack": 8}
    path = installed.work / "first.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return path


def test_the_installed_doe_plans_runs_reports_and_exports(installed):
    doe, work = installed.doe, installed.work
    assert doe.is_file() and doe.read_text("utf-8").startswith(f"#!{installed.python}")
    listed = installed.run(doe, "scenario", "list")
    for scenario in (ROOT / "sim" / "scenarios").glob("*.yaml"):
        assert scenario.stem in listed

    study = tiny_first(installed)
    installed.run(doe, "plan", study.name)
    folder = work / "runs" / "first"
    assert (folder / "design.csv").is_file()
    installed.run(doe, "run", study.name, "--jobs", "1")
    assert (folder / "results.csv").is_file() and (folder / "analysis").is_dir()
    installed.run(doe, "report", folder)
    report = folder / "report"
    assert (report / "report.html").is_file()
    provenance = (report / "report.md").read_text("utf-8")
    version = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["project"]["version"]
    assert f"navdoe {version} (not from a git checkout)" in provenance or not installed.git_project

    exported = work / "export"
    installed.run(doe, "robot", "export", folder / "jobs" / "p001-r1", "--out", exported)
    runtime = exported / "runtime"
    for module in ("robot/node.py", "robot/numpy_policy.py", "sim/observation.py",
                   "navdoe/errors.py"):
        assert (runtime / module).read_bytes() == (installed.site_packages / module).read_bytes()
