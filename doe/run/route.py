"""The DoE route of `doe compare`: the study's screen, then (sequential) the block its result
calls for and the second-order optimum, as a practitioner goes on from a two-level screen.

    route = doe_route(spec, folder, "sequential", pool, console)

``screen``      the study's design (`doe run`, resumed) and its analysis; the settings are its
                analysis/recommended.csv.
``sequential``  (the default) the screen as above, then axial points added to it as
                `doe augment --with axial --alpha face --factors F` adds them (alpha = 1: the
                region stays the screen's ranges; the combined design is a face-centred central
                composite design over F). F are the screen's active factors (the final model's),
                largest |effect| first, less any whose axial points the fraction cannot take
                (`doe augment`'s refusal, named in the notes); with fewer than two, the factors
                of largest |effect| make up two. The block carries 2 center runs per replicate
                when the screen has none (Myers, Montgomery & Anderson-Cook, Response Surface
                Methodology, 7.4: 2 or 3 suffice for the face-centred cube; with blocks they are
                what lets the square terms be told from the block effect). The second-order
                model over F (`doe analyze --model quadratic --factors F`) gives the settings of
                F (its optimum on the region, recommended.csv); the other factors keep the
                screen's recommendation (mid-range unless in the screen's model).

The augmented study lives in ``<folder>/compare/doe/`` (study.yaml with the ``augment:`` entry,
design.csv, jobs/, results.csv, analysis/, and the confirmation agents in confirm/, as `doe
confirm` would put them): the user's study folder keeps its own design. Its screen jobs are
relative symbolic links to the study's finished jobs/<id>/ (same ids, seeds and configs), so
only the added block is trained, and a rerun reuses every finished job of both. A study whose
design already supports the second-order model (axial or three-level points) takes one stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rich.console import Console

from doe.design.augment import Augment, augment_portion, with_entry
from doe.design.spec import StudySpec
from doe.run.backends import PoolSpec
from doe.run.folder import StudyFolder
from doe.run.jobs import JOBS_DIR, study_jobs
from doe.run.runner import run_study
from doe.run.study import analysis_options, analyze_study
from doe.stats.analysis import Analysis
from doe.stats.dataset import read_csv
from navdoe.errors import InputError

ROUTES = ("sequential", "screen")
ROUTE_DIR = "doe"  # <folder>/compare/doe/: the augmented study
SURFACE_CENTER_RUNS = 2


@dataclass(frozen=True)
class Route:
    """What the DoE route did: trainings spent, the settings it recommends (every factor), what
    its model predicts there, the response, the stages in words (``screen 8 + axial 6 (2
    center) over a2,a3``), the trainings at the end of each stage before the last, and notes."""

    trainings: int
    settings: dict[str, float]
    expected: float
    response: str
    stages: str
    stage_ends: tuple[int, ...] = ()
    notes: list[str] = field(default_factory=list)


def doe_route(spec: StudySpec, folder: StudyFolder, route: str, pool: PoolSpec,
              console: Console, target: StudyFolder) -> Route:
    """Run the DoE ``route`` (one of ROUTES) of ``spec`` in ``folder``, the augmented study in
    ``target``; InputError for a bad route, a design the axial points cannot extend, or jobs
    that fail."""
    if route not in ROUTES:
        raise InputError("--doe-route", None, f"one of {', '.join(ROUTES)} (got {route!r})")
    _run(spec, folder, pool, console)
    analysis, _ = analyze_study(spec, folder)
    prediction = analysis.predictions[0]
    settings = _recommended(folder)
    if route == "screen" or not isinstance(analysis, Analysis):
        stage = "screen" if isinstance(analysis, Analysis) else "design"
        notes = [] if stage == "screen" else [
            "the study's analysis is second-order already (axial or three-level points, or "
            "analysis.model: quadratic): the route has one stage"]
        return Route(spec.trainings, settings, prediction.fit, prediction.response,
                     f"{stage} {spec.trainings}", notes=notes)
    entry, notes = axial_block(spec, analysis)
    augmented = StudySpec.from_yaml(with_entry(spec.yaml_text(), entry), spec.source)
    console.print(f"[bold]DoE route[/]: the screen augmented with face-centred axial points over "
                  f"{', '.join(entry.factors or [])} in {target.path}", highlight=False)
    link_jobs(spec, folder, target)
    _run(augmented, target, pool, console)
    options = analysis_options(augmented, model="quadratic")
    surface, _ = analyze_study(augmented, target, options, factors=entry.factors,
                               response=prediction.response)
    settings.update(_recommended(target))
    added = augmented.trainings - spec.trainings
    center = entry.centers * spec.design.replicates
    stages = (f"screen {spec.trainings} + axial {added}"
              + (f" ({center} center)" if center else "")
              + f" over {','.join(entry.factors or [])}")
    return Route(augmented.trainings, settings, surface.predictions[0].fit, prediction.response,
                 stages, (spec.trainings,), notes)


def axial_block(spec: StudySpec, analysis: Analysis) -> tuple[Augment, list[str]]:
    """The face-centred axial block over the screen's active factors (see the module doc), and
    notes saying how its factors were chosen where that is not simply "the active ones"."""
    effect = analysis.term_effects().set_index("term").effect.abs()
    size = {f: float(effect.get(f, 0.0)) for f in analysis.factors}
    by_size = sorted(analysis.factors, key=lambda f: -size[f])
    active = [f for f in by_size if analysis.factors.index(f) in analysis.active_factors()]
    centers = 0 if spec.has_center_points else SURFACE_CENTER_RUNS
    notes: list[str] = []

    def block(factors: list[str]) -> Augment:
        return Augment.model_validate({"with": "axial", "alpha": "face", "factors": factors,
                                       "center_points": centers})

    chosen: list[str] = []
    error = ""
    for f in active + [f for f in by_size if f not in active]:
        if f not in active and len(chosen) >= 2:
            break
        try:
            augment_portion(block([*chosen, f]), spec.base_design, spec.runs)
        except ValueError as err:
            error = str(err)
            if f in active:
                notes.append(f"active factor {f} left out of the axial points: they need {err}")
            continue
        chosen.append(f)
    if len(chosen) < 2:
        raise InputError(spec.source, "design", f"a screen that takes axial points over two "
                         f"factors ({error}); or compare the screen alone: --doe-route screen")
    if len(active) < 2:
        named = ", ".join(active) if active else "no factor"
        notes.append(f"the screen found {named} active: the axial points go on the factors of "
                     f"largest |effect|, {', '.join(chosen)}")
    return block(chosen), notes


def link_jobs(spec: StudySpec, folder: StudyFolder, target: StudyFolder) -> None:
    """Link each of the study's job folders into ``target``'s jobs/ (relative symbolic links),
    so that the augmented study reuses them; drop links to jobs the study no longer has (their
    ids may now be the added block's, which must not train into the study's folder)."""
    ids = {job.job_id for job in study_jobs(spec)}
    jobs_dir = target.path / JOBS_DIR
    for old in jobs_dir.glob("*") if jobs_dir.is_dir() else ():
        if old.is_symlink() and old.name not in ids:
            old.unlink()
    for job_id in ids:
        link = target.job(job_id)
        if not (link.path.is_symlink() or link.path.exists()):
            link.link_to(folder.job(job_id))


def _run(spec: StudySpec, folder: StudyFolder, pool: PoolSpec, console: Console) -> None:
    """`doe run` of the study (resumed); InputError when a job failed."""
    report = run_study(spec, folder, pool, console=console)
    if report.results is None:
        raise InputError(folder.path, "jobs", f"a study whose jobs all finish ({len(report.failed)}"
                         f" failed: fix them and run `doe run {folder.path} --retry-failed`)")


def _recommended(folder: StudyFolder) -> dict[str, float]:
    """analysis/recommended.csv's settings."""
    table = read_csv(folder.analysis_dir / "recommended.csv")
    return {str(f): float(v) for f, v in zip(table.factor, table.value)}
