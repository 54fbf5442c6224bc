"""The report's figures read cleanly at the default study's size (102 runs: 2^5 x 3 replicates +
2 centre points per replicate) and at a small one (8 runs), at both widths (3.5 in and 7.16 in):
no two texts overlap, none leaves the figure, the replicates of a design point share its column
(its panel), and the report names the response it analyses. Hand-made studies (no training).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doe_cli import TINY, handmade_results, handmade_study, run
from matplotlib.figure import Figure
from matplotlib.text import Text

from doe.design.spec import StudySpec
from doe.report.figures import (
    CENTRE,
    DesignPoint,
    design_points,
    learning_curves,
    level_sign,
    points_figure,
)
from doe.report.tables import agent_values
from doe.run.folder import StudyFolder
from doe.run.jobs import study_jobs
from doe.run.study import analysis_options, training_logs
from doe.stats.analysis import analyze
from doe.stats.dataset import load_dataset
from doe.stats.plots import draw_plots
from doe.stats.style import wrap

PAPER = Path(__file__).resolve().parents[1] / "studies" / "paper.yaml"
WIDTHS = {"one": 3.5, "two": 7.16}


def drawn_texts(fig: Figure) -> list[Text]:
    """Every visible, non-empty text of ``fig`` as drawn (tick labels only of ticks in view)."""
    fig.draw_without_rendering()
    ticks, drawn = set(), []
    for ax in fig.axes:
        for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = min(limits), max(limits)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks.update(map(id, (tick.label1, tick.label2)))
                if ax.get_visible() and lo - 1e-9 <= tick.get_loc() <= hi + 1e-9:
                    drawn += [t for t in (tick.label1, tick.label2) if t.get_visible()]
    others = [t for t in fig.findobj(Text) if id(t) not in ticks and t.get_visible()
              and (t.axes is None or t.axes.get_visible())]
    return [t for t in others + drawn if t.get_text().strip()]


def text_problems(fig: Figure, gap: float = 1.0) -> list[tuple[str, ...]]:
    """Texts of ``fig`` that leave the figure or come closer than ``gap`` points to another."""
    boxes = [(t.get_text(), t.get_window_extent().padded(gap / 2 * fig.dpi / 72))
             for t in drawn_texts(fig)]
    edge = fig.bbox.padded(gap / 2 * fig.dpi / 72)
    out: list[tuple[str, ...]] = [("outside", s) for s, b in boxes
                                  if not (edge.contains(b.x0, b.y0) and edge.contains(b.x1, b.y1))]
    return out + [("overlap", s, t) for (s, p), (t, q) in itertools.combinations(boxes, 2)
                  if p.overlaps(q)]


def with_logs(spec: StudySpec, folder: StudyFolder, rows: int = 20) -> None:
    """A train_log.csv for every job: logistic learning curves to its own plateau."""
    rng = np.random.default_rng(1)
    total = spec.base_config.train.total_steps
    steps = np.linspace(total / rows, total, rows).round()
    for job in study_jobs(spec):
        top = rng.uniform(10, 95)
        curve = np.clip(top / (1 + np.exp(-(steps - 0.4 * total) / (0.1 * total)))
                        + rng.normal(0, 4, rows), 0, 100)
        path = folder.job(job.job_id).path
        path.mkdir(parents=True, exist_ok=True)
        pd.DataFrame({"env_steps": steps, "success_rate": curve, "mean_return": 3 * curve - 250,
                      "wall_time": steps / 1000}).to_csv(path / "train_log.csv", index=False)


def with_probe(folder: Path) -> None:
    """results.csv with a probe maze's columns: the agent's counts of 100 episodes on each of its
    rows."""
    results = pd.read_csv(folder / "results.csv")
    agent = results.groupby(["std_order", "seed"]).success_rate.transform("mean")
    results["maze_episodes"] = 100
    results["maze_successes"] = (100 - agent).round().astype(int)
    results["maze_collisions"] = 100 - results.maze_successes
    results["maze_timeouts"] = 0
    results["maze_success_rate"] = results.maze_successes.astype(float)
    results.to_csv(folder / "results.csv", index=False)


@pytest.fixture(scope="module")
def studies(tmp_path_factory) -> dict[int, tuple[StudySpec, StudyFolder]]:
    """By number of runs: the default study's plan (102) and the tiny study in 2 replicates (8),
    each with hand-made results (a maze probe's columns too) and training logs."""
    out = {}
    root = tmp_path_factory.mktemp("figures")
    spec = StudySpec.load(PAPER)
    paper = StudyFolder(root / "paper")
    paper.write_plan(spec)
    handmade_results(spec, paper, lambda job: 5 + (37 * job.point + 11 * job.replicate) % 91)
    out[102] = spec, paper
    tiny, _ = handmade_study(root)
    out[8] = StudySpec.load(tiny / "study.yaml"), StudyFolder(tiny)
    for spec, folder in out.values():
        with_probe(folder.path)
        with_logs(spec, folder)
    return out


def points_of(spec: StudySpec, folder: StudyFolder, response: str
              ) -> tuple[list[DesignPoint], pd.DataFrame]:
    values = agent_values(folder.read_results(), response)
    return design_points(study_jobs(spec), spec.factors), values


def test_the_default_studys_102_runs_are_33_design_points_with_their_replicates(studies):
    spec, _ = studies[102]
    points = design_points(study_jobs(spec), spec.factors)
    assert [p.label for p in points] == [*map(str, range(1, 33)), CENTRE]
    assert [len(p.jobs) for p in points] == [3] * 32 + [6]  # 2 centre points x 3 replicates
    for p in points[:-1]:
        assert {j.point for j in p.jobs} == {int(p.label)}
        assert [j.replicate for j in p.jobs] == [1, 2, 3]
    assert all(j.center_point for j in points[-1].jobs)
    assert (points[0].signs(), points[1].signs(), points[-2].signs(""), points[-1].signs()) == (
        "\u2212 \u2212 \u2212 \u2212 \u2212", "+ \u2212 \u2212 \u2212 \u2212", "+++++",
        "0 0 0 0 0")


def test_coded_levels_read_as_signs():
    assert [level_sign(c) for c in (1, -1, 0, 1.68179, -1.68179, 0.5)] == [
        "+", "\u2212", "0", "+\u03b1", "\u2212\u03b1", "+0.5"]


@pytest.mark.parametrize("runs", [102, 8])
@pytest.mark.parametrize("width", ["one", "two"])
@pytest.mark.parametrize("response", ["success_rate", "maze_success_rate"])
def test_the_per_design_point_figure_reads_cleanly(studies, runs, width, response):
    spec, folder = studies[runs]
    points, values = points_of(spec, folder, response)
    baselines = pd.DataFrame({"policy": ["DWA", "oracle"], "value": [61.7, 94.0],
                              "low": [59.9, 93.1], "high": [63.4, 94.8]})
    fig = points_figure(points, values, spec.factor_names, f"{response} (%)",
                        f"{response} (the analysed response): {len(values)} agents at "
                        f"{len(points)} design points", baselines, width=width)
    assert fig.get_figwidth() == WIDTHS[width]
    assert text_problems(fig) == []
    ax, grid = fig.axes
    # one column per design point: its mean (a bar) and its agents side by side around it
    means = next(line for line in ax.lines if line.get_marker() == "_")
    assert list(means.get_xdata()) == list(range(len(points)))
    agents = np.asarray(next(c for c in ax.containers).lines[0].get_xdata(), float)
    assert len(agents) == runs and np.all(np.abs(agents - np.round(agents)) < 0.4)
    labels = [t.get_text() for t in grid.get_xticklabels()]
    assert labels[0] == "1" and len(labels) <= len(points)
    if runs == 102:
        assert labels[-1] == CENTRE and 6 <= len(labels) <= (33 if width == "two" else 17)
    assert [t.get_text() for t in grid.get_yticklabels()] == spec.factor_names[::-1]


@pytest.mark.parametrize("runs", [102, 8])
@pytest.mark.parametrize("width", ["one", "two"])
@pytest.mark.parametrize("column", ["success_rate", "mean_return"])
def test_learning_curves_read_cleanly_one_panel_per_design_point(studies, runs, width, column):
    spec, folder = studies[runs]
    logs = training_logs(spec, folder)
    points = design_points([job for job, _ in logs], spec.factors)
    fig = learning_curves(logs, column, spec.factors, width)
    assert fig.get_figwidth() == WIDTHS[width]
    assert text_problems(fig) == []
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == len(points) == (33 if runs == 102 else 4)
    frames = [ax.get_window_extent() for ax in panels]
    for ax, point in zip(panels, points):
        assert ax.get_title().startswith(f"{point.label}: ")
        assert len(ax.lines) == len(point.jobs)
        title = ax.title.get_window_extent()  # over no other panel
        assert not any(title.overlaps(f) for other, f in zip(panels, frames) if other is not ax)
    assert len({ax.get_ylim() for ax in panels}) == 1 and len({ax.get_xlim() for ax in panels}) == 1
    # every column's lowest panel has its env-step labels
    columns: dict[float, list] = {}
    for ax in panels:
        columns.setdefault(round(ax.get_position().x0, 3), []).append(ax)
    for stack in columns.values():
        lowest = min(stack, key=lambda a: a.get_position().y0)
        assert any(t.get_text() for t in lowest.get_xticklabels())


@pytest.mark.parametrize("runs", [102, 8])
def test_the_analysis_plots_read_cleanly(studies, runs):
    spec, folder = studies[runs]
    data = load_dataset(folder.results_file, spec, response="maze_success_rate")
    figures = draw_plots(analyze(data, analysis_options(spec)))
    assert set(figures) == {"pareto", "normal", "half_normal", "main_effects", "interactions",
                            "residuals"}
    for stem, fig in figures.items():
        assert fig.get_figwidth() in WIDTHS.values(), stem
        assert text_problems(fig) == [], stem
        assert "maze_success_rate" in " ".join(t.get_text() for t in drawn_texts(fig)), stem


def test_a_crowd_of_significant_effects_is_named_where_there_is_room(studies, tmp_path):
    """Every one of the 31 effects of the 2^5 design significant, many of them alike: the
    (half-)normal plot names the largest, no two labels touching, none leaving the axes."""
    from doe.stats.plots import normal_plot
    from doe.stats.style import styled

    spec, _ = studies[102]
    folder = StudyFolder(tmp_path / "crowd")
    folder.write_plan(spec)
    coded = spec.runs.set_index("std_order")[[f"{n}_coded" for n in spec.factor_names]]
    sizes = np.linspace(2, 8, 31)
    terms = [t for k in range(1, 6) for t in itertools.combinations(range(5), k)]

    def rate(job) -> float:
        x = coded.loc[job.std_order].to_numpy(float)
        noise = (job.replicate - 2) * 0.5
        return round(50 + sum(b * np.prod(x[list(t)]) for b, t in zip(sizes, terms)) / 4 + noise)

    handmade_results(spec, folder, rate)
    a = analyze(load_dataset(folder.results_file, spec), analysis_options(spec))
    assert (a.term_effects().p_value < 0.05).sum() >= 25
    for half in (False, True):
        with styled():
            fig = normal_plot(a, half)
        named = [t for t in fig.axes[0].texts]
        assert 5 <= len(named) < 31 and text_problems(fig) == []  # not every one: no room
        frame = fig.axes[0].get_window_extent()
        assert all(frame.contains(*t.get_window_extent().min)
                   and frame.contains(*t.get_window_extent().max) for t in named)


def test_wrap_breaks_a_line_at_spaces_to_fit_its_width():
    text = "Rolling training success (%) of 102 runs at 33 design points, one line per replicate"
    lines = wrap(text, 3.4, 9).split("\n")
    assert len(lines) == 2 and " ".join(lines) == text
    assert wrap("short", 3.4, 9) == "short" and wrap("a\nb", 3.4, 9) == "a\nb"


# -- the report names the response it analyses ---------------------------------------------------

@pytest.fixture(scope="module")
def probed_report(tmp_path_factory) -> Path:
    """The tiny study in 2 replicates analysing its probe maze's success rate, reported."""
    root = tmp_path_factory.mktemp("probed")
    spec = {**TINY, "design": {**TINY["design"], "replicates": 2},
            "base": {**TINY["base"], "probes": {"maze": {"scenarios": ["E1-1", "E2-4"],
                                                          "episodes": 50}}},
            "analysis": {"response": "maze_success_rate"}}
    (root / "tiny.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    study = StudySpec.load(root / "tiny.yaml")
    folder = StudyFolder(root / "tiny")
    folder.write_plan(study)
    handmade_results(study, folder, lambda job: 10 + 20 * job.point + 3 * job.replicate)
    with_probe(folder.path)
    code, out = run("report", folder.path)
    assert code == 0, out
    return folder.path


def test_the_report_names_the_analysed_response_and_shows_its_figure(probed_report):
    md = (probed_report / "report" / "report.md").read_text()
    study = md.split("## 1. Study", 1)[1].split("## 2. Design", 1)[0]
    assert "- Analysed response: maze_success_rate (goal: maximize); success_rate is recorded" in \
        study
    assert ("Probe `maze`: 50 episodes on each of `E1-1`, `E2-4` (map planner + shield), "
            "pooled: maze_success_rate (%)") in study
    assert "response: success rate" not in md
    figures = probed_report / "report" / "figures"
    assert "](figures/success.png)" in md and "](figures/maze_success_rate.png)" in md
    assert md.index("figures/success.png") < md.index("figures/maze_success_rate.png")
    svg = (figures / "maze_success_rate.svg").read_text()
    assert "maze_success_rate (the analysed response)" in svg
    assert "(the analysed response)" not in (figures / "success.svg").read_text()
    for caption in ("Estimated effects and coefficients of maze_success_rate",
                    "Analysis of variance of maze_success_rate",
                    "Model summary of maze_success_rate",
                    "Predicted maze_success_rate at the recommended settings",
                    "Pareto chart of the effects on maze_success_rate",
                    "Main effects plot (mean maze_success_rate at each level)",
                    "the analysed response maze_success_rate with the Wilson 95% interval"):
        assert caption in md, caption
    table = pd.read_csv(probed_report / "report" / "tables" / "results.csv")
    agents = table[table.policy == "agent"]
    results = pd.read_csv(probed_report / "results.csv").groupby("std_order").first()
    assert list(agents.maze_success_rate) == list(results.maze_success_rate.loc[agents.std_order])
    assert (agents.maze_success_rate_low < agents.maze_success_rate).all()
    assert (agents.maze_success_rate < agents.maze_success_rate_high).all()


def test_a_study_of_success_rate_shows_one_per_point_figure_and_says_so(tmp_path):
    folder, _ = handmade_study(tmp_path)
    code, out = run("report", folder)
    assert code == 0, out
    md = (folder / "report" / "report.md").read_text()
    assert "- Analysed response: success_rate (goal: maximize)." in md
    assert "success_rate (the analysed response) of every agent on `test`" in md
    assert "coded levels of the factors (+ high, \u2212 low) " in md  # no centre, no axial point
    assert "(C: the centre points" not in md
    assert {p.stem for p in (folder / "report" / "figures").glob("*.png")} >= {"success"}
    assert not list((folder / "report" / "figures").glob("*success_rate*"))


@pytest.mark.parametrize("episodes", [1, 5])
def test_trajectory_panels_titles_fit_however_many_episodes(episodes):
    """Each panel's title lists every drawn episode's outcome: wrapped to its panel."""
    from agent.config import TrainConfig
    from doe.report.figures import scenario_figure, trajectory_panels, trajectory_scenarios
    from sim import load_scenario
    from sim.episode import Episode

    def still(scenario: str, steps: int = 150) -> Episode:  # the robot and the obstacles stay put
        moving = len(load_scenario(scenario).moving.radii)
        return Episode(np.zeros((steps + 1, 3)), np.ones((steps + 1, moving, 2)),
                       np.zeros((steps + 1, 8)), np.zeros(steps), np.zeros((steps, 5)),
                       "timeout", 0.0)

    rollouts = {s: [still(s)] * episodes for s in trajectory_scenarios(TrainConfig())}
    title = "p002-r1: a = (0.01, 20, 0.01, 1, 0.1), seed 972891866"
    assert text_problems(trajectory_panels(rollouts, title)) == []
    assert text_problems(scenario_figure("E2-4", rollouts["E2-4"], title)) == []
