"""`doe report`: a study's self-contained report for a paper, in ``DIR/report/``.

    report.md  report.html      the study, design, results, analysis, recommendation,
                                confirmation and trajectories, with numbered tables and figures
    tables/<name>.csv|.tex      every table (LaTeX: booktabs, for \\input in a paper)
    figures/                    the analysis plots, the learning curves of all runs and, for a
                                policy, its trajectories in every test scenario

The numbers come from the study folder's files: results.csv, design.csv, analysis/ (analysed
first if missing or older than results.csv), the jobs' training logs and confirm.csv. The report
is built in ``DIR/report.partial/`` and then replaces ``DIR/report/`` whole, so that no file of
an earlier report stays behind.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from agent.evaluate import ProgressFn
from agent.policy import POLICY_FILE
from doe.design.spec import StudySpec
from doe.report.document import (
    Block,
    Bullets,
    Code,
    Heading,
    Image,
    TableBlock,
    Text,
    to_html_document,
    to_markdown_document,
)
from doe.report.figures import TRAJECTORY_CSV, TRAJECTORY_PNG, learning_curves, save_png
from doe.report.tables import (
    Table,
    aliases_table,
    analysis_table,
    design_table,
    factors_table,
    results_table,
)
from doe.run.folder import ANALYSIS_DIR, REPORT_DIR, StudyFolder
from doe.run.study import ensure_analysis, training_logs
from doe.stats.verdict import verdict_of
from navdoe.atomic import write_text, write_with
from navdoe.errors import InputError

PLOTS = {  # captions of the analysis plots, in the order of the report (other PNGs follow)
    "pareto.png": "Pareto chart of the effects with the critical line",
    "normal.png": "Normal probability plot of the effects (significant ones labelled)",
    "half_normal.png": "Half-normal probability plot of the effects (significant ones labelled)",
    "main_effects.png": "Main effects plot (mean response at each level)",
    "interactions.png": "Interaction plot matrix",
    "residuals.png": "Residual plots: normal probability, versus fits, histogram, versus order",
}


def default_policy(folder: StudyFolder) -> Path | None:
    """The first confirmation agent's folder, when `doe confirm` has trained it."""
    agent = folder.agent(1)
    return agent.path if agent.trained() else None


def write_report(spec: StudySpec, folder: StudyFolder, policy: Path | None = None,
                 gif: bool = False, episodes: int = 1, progress: ProgressFn | None = None
                 ) -> Path:
    """Write ``folder/report/`` (see the module doc); return the path of report.html.

    ``policy``: a trained policy folder whose trajectories the report shows (default: the first
    confirmation agent, if any); ``gif`` adds an animated GIF per scenario.
    """
    from doe.report.figures import trajectory_figures

    results = folder.read_results()
    if policy is not None and not (policy / POLICY_FILE).is_file():
        raise InputError(policy, None, "a trained policy folder (policy.pt and config.yaml, as "
                         "`doe train` or `doe confirm` write them)")
    policy = policy or default_policy(folder)
    if gif and policy is None:
        raise InputError("--gif", None, "a policy to animate: --policy DIR, or run `doe confirm` "
                         "first")
    analysed = ensure_analysis(spec, folder)
    staging = folder.path / f"{REPORT_DIR}.partial"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        blocks = _study(spec, folder) + _results(spec, folder, results, staging)
        blocks += _analysis(folder, staging, analysed) + _recommendation(folder)
        blocks += _confirmation(folder)
        if policy is not None:
            trajectory_figures(policy, staging / "figures" / "trajectories", episodes, gif,
                               progress=progress)
            blocks += _trajectories(policy, staging, gif)
        for block in blocks:
            if isinstance(block, TableBlock):
                block.table.write(staging / block.folder)
        title = f"Study {spec.name}: reward weights of a DQN navigator by Design of Experiments"
        write_text(staging / "report.md", to_markdown_document(title, blocks))
        write_text(staging / "report.html", to_html_document(title, blocks))
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    target = folder.report_dir
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)
    return target / "report.html"


def _study(spec: StudySpec, folder: StudyFolder) -> list[Block]:
    design, base = spec.two_level_design, spec.base_config
    d, ev = spec.design, base.eval
    runs = (f"{design.runs} design points x {d.replicates} replicate(s)"
            + (f" + {d.center_points} center point(s) per replicate" if d.center_points else "")
            + f" = {spec.trainings} trainings")
    blocks: list[Block] = [
        Heading("1. Study"),
        Bullets((
            f"Design: {design.describe()}; {runs}; run order "
            + (f"randomized with the study seed {spec.seed}" if d.randomize else "not randomized")
            + ("; each replicate is a block" if d.blocks else "") + ".",
            f"Training: {base.train.total_steps:,} env steps on scenario `{base.scenario.train}`.",
            f"Evaluation: {ev.repeats} independent repeats of {ev.episodes} episodes on the unseen "
            f"scenario `{base.scenario.eval}`; response: success rate (%), the share of episodes "
            "that reach the goal without collision within the step limit.",
            f"Analysis: alpha = {spec.analysis.alpha}, transform {spec.analysis.transform}"
            + (", hierarchical backward elimination" if spec.analysis.reduce else "") + ".",
        )),
        TableBlock(factors_table(spec)),
    ]
    if design.kind == "fractional":
        blocks.append(Text(f"Generators: {design.generators_text()}; defining relation: "
                           f"{design.relation_text()}."))
        blocks.append(TableBlock(aliases_table(spec)))
    study_file = folder.study_file
    text = study_file.read_text(encoding="utf-8") if study_file.is_file() else ""
    if text:
        blocks += [Text("The study file (`study.yaml`):"), Code(text, "yaml")]
    return blocks


def _results(spec: StudySpec, folder: StudyFolder, results: pd.DataFrame, staging: Path
             ) -> list[Block]:
    design = folder.read_design(spec)
    blocks: list[Block] = [Heading("2. Design"), TableBlock(design_table(design)),
                           Heading("3. Results"),
                           TableBlock(results_table(results, spec.factor_names))]
    logs = training_logs(spec, folder)
    if logs:
        save_png(learning_curves(logs), staging / "figures" / "learning_curves.png")
        blocks.append(Image("figures/learning_curves.png", "Learning curves of every run: the "
                            "rolling success rate and mean return of the training episodes"))
    return blocks


def _analysis(folder: StudyFolder, staging: Path, analysed: bool) -> list[Block]:
    source = f"`{ANALYSIS_DIR}/`" + (" (analysed now with the study's settings)" if analysed
                                     else " (as `doe analyze` wrote it)")
    blocks: list[Block] = [Heading("4. Analysis"), Text(f"From {source}.")]
    notes = folder.analysis_dir / "notes.txt"
    if notes.is_file():
        lines = [ln.strip() for ln in notes.read_text(encoding="utf-8").splitlines() if ln.strip()]
        blocks.append(Bullets(tuple(f"Note: {ln}" for ln in lines)))
    for name in ("effects", "anova", "model_summary", "lenth", "variance", "glm"):
        frame = folder.read_analysis(name)
        if frame is not None:
            blocks.append(TableBlock(analysis_table(name, frame)))
    order = list(PLOTS)
    plots = sorted(folder.analysis_dir.glob("*.png"),
                   key=lambda p: (order.index(p.name) if p.name in order else len(order), p.name))
    for src in plots:
        write_with(staging / "figures" / src.name, lambda p, s=src: shutil.copyfile(s, p))
        blocks.append(Image(f"figures/{src.name}",
                            PLOTS.get(src.name, src.stem.replace("_", " ").capitalize())))
    return blocks


def _recommendation(folder: StudyFolder) -> list[Block]:
    recommended = folder.read_analysis("recommended")
    prediction = folder.read_analysis("prediction")
    p = prediction.iloc[0]
    level = f"{100 * p.level:g}%"
    return [
        Heading("5. Recommendation"),
        TableBlock(analysis_table("recommended", recommended)),
        Text(f"Predicted {p.response} at the recommended settings: {p.fit:.4g}, {level} CI "
             f"[{p.ci_low:.4g}, {p.ci_high:.4g}], {level} PI [{p.pi_low:.4g}, {p.pi_high:.4g}] "
             f"(model: {p.terms})."),
        TableBlock(analysis_table("prediction", prediction)),
    ]


def _confirmation(folder: StudyFolder) -> list[Block]:
    table = folder.read_confirmation()
    blocks: list[Block] = [Heading("6. Confirmation")]
    if table is None:
        return blocks + [Text("Not run yet: `doe confirm` trains new agents at the recommended "
                              "settings and checks them against the prediction interval.")]
    level = float(folder.read_analysis("prediction").level.iloc[0])
    summary = table[table.row != "repeat"].drop(columns=["repeat"])
    return blocks + [
        *(Text(v.message()) for v in verdict_of(table, level)),
        TableBlock(Table("confirm", "Confirmation agents at the recommended settings: mean "
                         "success rate (%) over their evaluation repeats against the one-agent "
                         "prediction interval, and the mean of the agents against the interval "
                         "for a mean of that many agents", summary.reset_index(drop=True),
                         {"row": "", "agent": "Agent", "seed": "Seed", "episodes": "Episodes",
                          "successes": "Successes", "collisions": "Collisions",
                          "timeouts": "Timeouts", "success_rate": "Success (%)",
                          "predicted": "Predicted", "low": "Low", "high": "High",
                          "inside": "Inside"})),
    ]


def _trajectories(policy: Path, staging: Path, gif: bool) -> list[Block]:
    folder = staging / "figures" / "trajectories"
    outcomes = pd.read_csv(folder / TRAJECTORY_CSV)
    blocks: list[Block] = [
        Heading("7. Trajectories"),
        Text(f"The greedy policy of `{policy}` from each scenario's start pose: the robot's "
             "path, the moving obstacles' tracks (and where they were at the end), start S and "
             "goal G."),
        Image(f"figures/trajectories/{TRAJECTORY_PNG}", "Trajectories in the test scenario and "
              "every maze scenario"),
        TableBlock(Table("trajectories", "Outcome of each drawn episode", outcomes,
                         {"scenario": "Scenario", "episode": "Episode", "outcome": "Outcome",
                          "steps": "Steps", "path_length": "Path (m)"})),
    ]
    files = [f"[{s}](figures/trajectories/{s}.png)" + (f" ([GIF](figures/trajectories/{s}.gif))"
                                                        if gif else "")
             for s in dict.fromkeys(outcomes.scenario)]
    return blocks + [Text("Per scenario: " + ", ".join(files) + ".")]
