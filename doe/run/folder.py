"""A study's folder, ``runs/<study name>/`` unless ``--out`` names another, and what is in it.

    study.yaml          a copy of the spec (`doe plan`, `doe run`)
    trainer_dir.txt     where the spec's ``trainer:`` module is imported from (its own folder)
    design.csv          the design: std_order, run_order, actual and coded levels
    jobs/<job_id>/      one folder per training (``doe.run.jobs.JobFolder``)
    results.csv         one row per (training, evaluation repeat), once every job is done
    analysis/           `doe analyze`: effects.csv, anova.csv, ..., recommended.csv, the plots
    confirm/agent-<k>/  `doe confirm`: confirmation agent k (a job folder)
    confirm.csv         `doe confirm`: the agents against the prediction interval
    report/             `doe report`

Every file is written atomically; the study's lock (``doe.run.lock``) is ``.lock`` in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from doe.design.spec import StudySpec
from doe.run.jobs import JOBS_DIR, JobFolder
from doe.stats.dataset import read_csv
from navdoe.atomic import write_text, write_with
from navdoe.errors import InputError

DEFAULT_ROOT = Path("runs")
STUDY_FILE = "study.yaml"
TRAINER_DIR_FILE = "trainer_dir.txt"
DESIGN_FILE = "design.csv"
RESULTS_FILE = "results.csv"
ANALYSIS_DIR = "analysis"
CONFIRM_DIR = "confirm"
CONFIRM_FILE = "confirm.csv"
DESIRABILITY_CONFIRM_FILE = "confirm_desirability.csv"  # `doe confirm --desirability`
REPORT_DIR = "report"


@dataclass(frozen=True)
class StudyFolder:
    """The folder of one study; every property names one of its files (see the module doc)."""

    path: Path

    @classmethod
    def of(cls, spec: StudySpec, out: Path | None = None) -> StudyFolder:
        """``out``, or the study's default folder ``runs/<name>``."""
        return cls(out if out is not None else DEFAULT_ROOT / spec.name)

    @classmethod
    def open(cls, source: Path) -> tuple[StudySpec, StudyFolder]:
        """The spec and folder of ``source``: a study folder (it holds study.yaml) or a study
        YAML file (its default folder)."""
        if source.is_dir():
            folder = cls(source)
            if not folder.study_file.is_file():
                raise InputError(source, None, "a study folder with a study.yaml (as `doe plan` "
                                 "or `doe run` write it), or a study YAML file")
            spec = StudySpec.load(folder.study_file)
            recorded = folder.path / TRAINER_DIR_FILE
            if spec.trainer is not None and recorded.is_file():
                spec.set_trainer_dir(Path(recorded.read_text(encoding="utf-8").strip()))
            return spec, folder
        spec = StudySpec.load(source)
        return spec, cls.of(spec)

    @property
    def study_file(self) -> Path:
        return self.path / STUDY_FILE

    @property
    def design_file(self) -> Path:
        return self.path / DESIGN_FILE

    @property
    def results_file(self) -> Path:
        return self.path / RESULTS_FILE

    @property
    def analysis_dir(self) -> Path:
        return self.path / ANALYSIS_DIR

    @property
    def confirm_file(self) -> Path:
        return self.path / CONFIRM_FILE

    @property
    def desirability_confirm_file(self) -> Path:
        return self.path / DESIRABILITY_CONFIRM_FILE

    @property
    def report_dir(self) -> Path:
        return self.path / REPORT_DIR

    def job(self, job_id: str) -> JobFolder:
        """The folder of one training of the design."""
        return JobFolder(self.path / JOBS_DIR / job_id)

    def agent(self, k: int, prefix: str = "agent") -> JobFolder:
        """The folder of confirmation agent ``k`` (1, 2, ...): ``agent-<k>`` at the
        recommendation, ``best-<k>`` at the best observed design point."""
        return JobFolder(self.path / CONFIRM_DIR / f"{prefix}-{k}")

    def study_name(self) -> str | None:
        """The name in study.yaml, or None when there is none (or it is unreadable)."""
        try:
            data = yaml.safe_load(self.study_file.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError):
            return None
        return data.get("name") if isinstance(data, dict) else None

    def augmented_blocks(self) -> int:
        """How many blocks study.yaml's ``augment:`` list adds (0 without one)."""
        try:
            data = yaml.safe_load(self.study_file.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError):
            return 0
        added = data.get("augment") if isinstance(data, dict) else None
        return len(added) if isinstance(added, list) else 0

    def write_plan(self, spec: StudySpec) -> Path:
        """Write design.csv and study.yaml (the spec as written); return design.csv's path."""
        table = spec.design_table()
        write_with(self.design_file, lambda p: table.to_csv(p, index=False))
        write_text(self.study_file, spec.yaml_text())
        if spec.trainer is not None:  # the copy is read from here: remember the module's folder
            write_text(self.path / TRAINER_DIR_FILE, f"{spec.trainer_dir}\n")
        return self.design_file

    def write_results(self, table: pd.DataFrame) -> Path:
        write_with(self.results_file, lambda p: table.to_csv(p, index=False))
        return self.results_file

    def read_results(self) -> pd.DataFrame:
        """results.csv (InputError when the study has not finished)."""
        return read_csv(self.results_file)

    def read_design(self, spec: StudySpec) -> pd.DataFrame:
        """design.csv, or the spec's design table when the folder lacks it."""
        return read_csv(self.design_file) if self.design_file.is_file() else spec.design_table()

    def read_analysis(self, name: str) -> pd.DataFrame | None:
        """``analysis/<name>.csv``, or None when the analysis did not write it."""
        path = self.analysis_dir / f"{name}.csv"
        return read_csv(path) if path.is_file() else None

    def read_confirmation(self, desirability: bool = False) -> pd.DataFrame | None:
        """confirm.csv (with ``desirability``: confirm_desirability.csv), or None before `doe
        confirm` (with --desirability)."""
        path = self.desirability_confirm_file if desirability else self.confirm_file
        return read_csv(path) if path.is_file() else None
