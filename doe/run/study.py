"""What reports and confirmations read from a study folder: the spec, results.csv, the analysis
(run when missing or older than results.csv) and the jobs' training logs."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from agent.train import LOG_FILE
from doe.design.spec import Job, StudySpec
from doe.run.runner import RESULTS_FILE, plan_jobs
from doe.stats.dataset import from_results, read_csv
from navdoe.errors import InputError

ANALYSIS_DIR = "analysis"
ANALYSIS_FILES = ("effects.csv", "anova.csv", "model_summary.csv", "recommended.csv",
                  "prediction.csv")
STUDY_FILE = "study.yaml"


def load_study(source: Path, out: Path | None = None) -> tuple[StudySpec, Path]:
    """The spec and folder of ``source``: a study folder (with study.yaml) or a study YAML whose
    folder is ``out`` (default ``runs/<name>``)."""
    if source.is_dir():
        if not (source / STUDY_FILE).is_file():
            raise InputError(source, None, "a study folder with a study.yaml (as `doe run` writes "
                             "it), or a study YAML file")
        return StudySpec.load(source / STUDY_FILE), source
    spec = StudySpec.load(source)
    return spec, out or Path("runs") / spec.name


def read_results(folder: Path) -> pd.DataFrame:
    """The study's results.csv (InputError when the study has not finished)."""
    return read_csv(folder / RESULTS_FILE)


def ensure_analysis(spec: StudySpec, folder: Path) -> tuple[Path, bool]:
    """``folder/analysis``, analysed now with the spec's settings if it lacks a file the report
    needs or is older than results.csv; returns the folder and whether it was analysed now."""
    from doe.stats.analysis import analyze
    from doe.stats.plots import draw_plots, save_plots

    target, results = folder / ANALYSIS_DIR, folder / RESULTS_FILE
    table = read_results(folder)
    newest = results.stat().st_mtime
    if all((target / n).is_file() and (target / n).stat().st_mtime >= newest
           for n in ANALYSIS_FILES):
        return target, False
    data = from_results(table, str(results), spec)
    try:
        result = analyze(data, spec.analysis_settings)
    except ValueError as err:
        raise InputError(spec.source, "analysis.transform", str(err)) from None
    result.write(target)
    save_plots(draw_plots(result), target)
    return target, True


def read_analysis(folder: Path, name: str) -> pd.DataFrame | None:
    """``analysis/<name>.csv`` of a study folder, or None when the analysis did not write it."""
    path = folder / ANALYSIS_DIR / f"{name}.csv"
    return read_csv(path) if path.is_file() else None


def training_logs(spec: StudySpec, folder: Path) -> list[tuple[Job, pd.DataFrame]]:
    """Every job's train_log.csv that exists, in standard order."""
    logs = []
    for p in sorted(plan_jobs(spec, folder), key=lambda p: (p.job.std_order, p.job.replicate)):
        path = p.folder.path / LOG_FILE
        if path.is_file():
            logs.append((p.job, pd.read_csv(path)))
    return logs
