"""`doe tune`: Optuna's samplers over a study's factors, each trial one job of the study's runner.

    spec, folder = StudyFolder.open(Path("runs/paper"))
    result = tune(spec, folder, "tpe", trials=32, batch=4, pool=pool_spec("loky", 2, None))

The factors are continuous parameters on [low, high] (an integer config key of the built-in DQN
navigator: an integer parameter). Trial ``n`` (0, 1, ...) is a job in
``<folder>/tune/<sampler>/jobs/t<n>/`` trained by the study's trainer with training seed
``(StudyStream.TUNING, n)`` of the study seed, on the same pool, resumable like every job of
``doe run``; its value is the mean of the study's response (``analysis.response``; default the
success rate, with a trainer the first key it returns) over the job's rows, maximized or
minimized per ``analysis.goal``.

The trials live in a real Optuna storage, ``<folder>/tune/optuna.db`` (SQLite; one Optuna study
per sampler), asked and told through Optuna's ask-and-tell interface in batches of ``batch``
trials: every trial of a batch is asked before any of it is trained, and a batch is asked when
every earlier one is told. Trial n's sampler is seeded with ``(StudyStream.TUNING, n, 1)``. So
what a trial is asked depends only on the trials before its batch and on the study seed: a
killed `doe tune` resumes where it stopped (a trial asked but not told is resumed from its job;
a job that finished is told), and gives the trials an uninterrupted run gives, whatever the
pool. ``<folder>/tune/<sampler>/trials.csv`` lists them. Each trial is told with user
attributes for optuna-dashboard: its job folder, training seed and mean responses.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd
from rich.console import Console

from agent.seeding import derive_seed
from doe.design.seeding import StudyStream
from doe.design.spec import StudySpec, get_path
from doe.run.backends import PoolSpec, open_pool
from doe.run.folder import StudyFolder
from doe.run.jobs import Job, JobFolder, State, config_hash
from doe.run.lock import study_lock
from doe.run.runner import PlannedJob, job_statuses, run_packs
from doe.run.trainer import Trainer, study_trainer
from doe.stats.dataset import DEFAULT_RESPONSE
from navdoe.atomic import write_with
from navdoe.errors import InputError

if TYPE_CHECKING:
    import optuna

SAMPLERS = ("tpe", "random", "gp")
TUNE_DIR = "tune"
STORAGE_FILE = "optuna.db"
TRIALS_FILE = "trials.csv"


def tune_dir(folder: StudyFolder, sampler: str) -> Path:
    """``<folder>/tune/<sampler>/``: the sampler's trials.csv and trial jobs."""
    return folder.path / TUNE_DIR / sampler


def trial_seed(spec: StudySpec, number: int) -> int:
    """The training seed of trial ``number`` (the same for every sampler)."""
    return derive_seed(spec.seed, StudyStream.TUNING, number)


def make_sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    """Optuna's sampler ``name`` (tpe, random or gp) seeded with ``seed``."""
    import optuna

    samplers = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler,
                "gp": optuna.samplers.GPSampler}
    return samplers[name](seed=seed)


@dataclass(frozen=True)
class Tuning:
    """A finished `doe tune`: its trials (trials.csv) and the best one's settings."""

    trials: pd.DataFrame
    path: Path
    response: str
    best: dict[str, float | int] | None  # None when no trial completed
    best_number: int | None
    failed: dict[str, str]


def tune(spec: StudySpec, folder: StudyFolder, sampler: str, trials: int, batch: int,
         pool: PoolSpec, console: Console | None = None) -> Tuning:
    """Run ``trials`` Optuna trials of ``sampler`` on the study (resuming the stored ones) and
    write trials.csv. InputError for a bad sampler, count or a storage of another setup."""
    import optuna

    if sampler not in SAMPLERS:
        raise InputError("--sampler", None, f"one of {', '.join(SAMPLERS)} (got {sampler!r})")
    for flag, value in (("--trials", trials), ("--batch", batch)):
        if value < 1:
            raise InputError(flag, None, f"a positive number (got {value})")
    console = console or Console()
    trainer = study_trainer(spec, study_folder=folder.path)
    here = tune_dir(folder, sampler)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with open_pool(pool) as n_jobs, study_lock(here) as started:
        study = _open_study(spec, folder, sampler, batch)
        console.print(f"[bold]Tuning study {spec.name}[/] with Optuna's {sampler} sampler: "
                      f"{trials} trials in batches of {batch} on {pool.describe()} "
                      f"({folder.path / TUNE_DIR / STORAGE_FILE})", highlight=False)
        response = spec.analysis.response or (DEFAULT_RESPONSE if spec.trainer is None else None)
        failed: dict[str, str] = {}
        for start in range(0, trials, batch):
            numbers = range(start, min(start + batch, trials))
            stored = {t.number: t for t in study.get_trials(deepcopy=False)}
            if all(n in stored and stored[n].state.is_finished() for n in numbers):
                continue
            planned = {n: _plan_trial(spec, trainer, study, sampler, n, here, stored.get(n))
                       for n in numbers}
            todo = {p.job_id for n, p in planned.items()
                    if not (n in stored and stored[n].state.is_finished())}
            share_trials(folder, sampler, [p for p in planned.values() if p.job_id in todo])
            statuses = job_statuses(list(planned.values()), None)
            run = {i for i in todo if statuses[i].state is not State.DONE}
            if run:
                run_packs(console, spec, trainer, list(planned.values()), run, n_jobs, started)
            statuses = job_statuses(list(planned.values()), None)
            for n, p in planned.items():
                if p.job_id not in todo:
                    continue
                if statuses[p.job_id].state is State.DONE:
                    results = trainer.responses(p.folder)
                    response = response or next(iter(results))
                    _describe_trial(study, n, p, results)
                    study.tell(n, results.get(response, float("nan")))
                else:
                    failed[p.job_id] = statuses[p.job_id].error or "failed"
                    study.tell(n, state=optuna.trial.TrialState.FAIL)
        table = trials_table(spec, study, response or "value")
        path = here / TRIALS_FILE
        write_with(path, lambda p: table.to_csv(p, index=False))
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    best = study.best_trial if done else None
    return Tuning(table, path, response or "value",
                  None if best is None else {k: best.params[k] for k in spec.factor_names},
                  None if best is None else best.number, failed)


def _open_study(spec: StudySpec, folder: StudyFolder, sampler: str, batch: int
                ) -> optuna.Study:
    """The sampler's Optuna study in tune/optuna.db; InputError when it was made for other
    factors, another goal or another batch size."""
    import optuna

    storage = f"sqlite:///{(folder.path / TUNE_DIR / STORAGE_FILE).resolve()}"
    direction = spec.analysis.goal
    study = optuna.create_study(storage=storage, study_name=sampler, direction=direction,
                                load_if_exists=True)
    setup = {"factors": json.dumps({k: [f.low, f.high] for k, f in spec.factors.items()}),
             "batch": batch, "seed": spec.seed}
    if not study.user_attrs:
        for key, value in setup.items():
            study.set_user_attr(key, value)
    stored = {k: study.user_attrs.get(k) for k in setup}
    if stored != setup or study.direction.name.lower() != direction:
        what = ", ".join(f"{k} {stored[k]}" for k in setup if stored[k] != setup[k]) or \
            f"goal {study.direction.name.lower()}"
        raise InputError(folder.path / TUNE_DIR / STORAGE_FILE, sampler, f"trials of this "
                         f"study's factors, goal, seed and --batch (they were made with {what}); "
                         "rerun with those, or remove the tune folder to start again")
    return study


def share_trials(folder: StudyFolder, sampler: str, planned: list[PlannedJob]) -> None:
    """Link each planned trial that has no job folder yet to another sampler's finished job of
    the same config (same settings and seed: samplers that start at random draw the same first
    trials), so it is not trained twice."""
    for p in planned:
        if p.folder.path.exists() or p.folder.path.is_symlink():
            continue
        for other in SAMPLERS:
            done = JobFolder(tune_dir(folder, other) / "jobs" / p.job_id)
            state = done.state() if other != sampler and done.path.is_dir() else None
            if state and state.get("state") == State.DONE.value \
                    and state.get("config_hash") == p.config_hash:
                p.folder.link_to(done)
                break


def _plan_trial(spec: StudySpec, trainer: Trainer, study: optuna.Study, sampler: str,
                number: int, here: Path, stored: optuna.trial.FrozenTrial | None) -> PlannedJob:
    """Trial ``number`` as a runner job: asked now if the storage lacks it, else its stored
    parameters (a trial interrupted while being asked gets the ones it lacks)."""
    import optuna

    study.sampler = make_sampler(sampler, derive_seed(spec.seed, StudyStream.TUNING, number, 1))
    if stored is None:
        trial = study.ask()
        if trial.number != number:
            raise InputError(study.study_name, None, f"trial {number} next in the storage (it "
                             f"holds trial {trial.number}: remove the tune folder)")
    else:
        trial = optuna.trial.Trial(study, stored._trial_id)
    base = spec.base_config if spec.trainer is None else None
    levels = {}
    for name, f in spec.factors.items():
        integer = base is not None and isinstance(get_path(base, f.path), int)
        levels[name] = (trial.suggest_int(name, int(f.low), int(f.high)) if integer
                        else trial.suggest_float(name, f.low, f.high))
    seed = trial_seed(spec, number)
    job = Job(job_id=f"t{number:04d}", std_order=number + 1, run_order=number + 1,
              point=number + 1, replicate=1, block=1, center_point=False, seed=seed,
              levels=levels, overrides={f.path: levels[n] for n, f in spec.factors.items()})
    config = trainer.job_config(spec, job)
    return PlannedJob(job, config, config_hash(config), JobFolder(here / "jobs" / job.job_id))


def _describe_trial(study: optuna.Study, number: int, planned: PlannedJob,
                    results: dict[str, float]) -> None:
    """Trial ``number``'s user attributes, which optuna-dashboard shows beside its parameters:
    its job folder and training seed, and each of the job's responses (means over its rows)."""
    import optuna

    stored = next(t for t in study.get_trials(deepcopy=False) if t.number == number)
    trial = optuna.trial.Trial(study, stored._trial_id)
    trial.set_user_attr("job", str(planned.folder.path))
    trial.set_user_attr("seed", planned.job.seed)
    for name, value in results.items():
        trial.set_user_attr(name, value)


def record_confirmation(folder: StudyFolder, sampler: str, confirmation: dict[str, Any]) -> None:
    """Keep a confirmation of the sampler's best settings (``doe compare``) as the user attribute
    ``confirmation`` of its Optuna study, for optuna-dashboard."""
    import optuna

    storage = f"sqlite:///{(folder.path / TUNE_DIR / STORAGE_FILE).resolve()}"
    optuna.load_study(study_name=sampler, storage=storage).set_user_attr("confirmation",
                                                                         confirmation)


def trials_table(spec: StudySpec, study: optuna.Study, response: str) -> pd.DataFrame:
    """trials.csv: number, state, the factors' values, the training seed and the response."""
    rows = [{"number": t.number, "state": t.state.name.lower(),
             **{n: t.params.get(n) for n in spec.factor_names},
             "seed": trial_seed(spec, t.number), response: t.value}
            for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)]
    return pd.DataFrame(rows, columns=["number", "state", *spec.factor_names, "seed", response])
