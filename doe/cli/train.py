"""`doe train`, `evaluate`, `baseline`, `rollout`: train and evaluate one agent, evaluate a
trained policy or a planner on any scenario, draw a policy's trajectories."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console
from rich.table import Table

from agent.config import TrainConfig, config_paths, parse_set_options, resolve_config
from doe.cli.progress import progress_bar, rich_progress
from navdoe.errors import InputError

if TYPE_CHECKING:  # torch is imported only when a command runs
    from agent.evaluate import EvalResult, ProgressFn

CONFIG_KEYS = "Config keys for --set: " + ", ".join(config_paths())
SET_HELP = "Override a config key, e.g. --set reward.a3=0.5 (repeatable)."
SEED_HELP = "Seed of every random draw of the run (default: the config's seed)."
SCENARIO_HELP = "Scenario name or YAML file (default: the config's scenario.eval)."


def overrides(set_options: list[str], seed: int | None) -> dict[str, Any]:
    """The ``--set`` overrides, with ``--seed`` as the config's seed (the one way to set it)."""
    values = parse_set_options(set_options)
    if "seed" in values:
        raise InputError("--set", "seed", "a config key other than seed (the seed is --seed N)")
    return values if seed is None else {**values, "seed": seed}


def load_train_config(study: Path, set_options: list[str], seed: int | None = None
                      ) -> TrainConfig:
    """The study's base config (``base:``, seeded with the study's ``seed``) with ``--set`` and
    ``--seed`` applied and validated."""
    from doe.design.spec import StudySpec

    spec = StudySpec.load(study)
    return resolve_config(spec.base, {"seed": spec.seed, **overrides(set_options, seed)},
                          source="--set")


def eval_table(title: str, result: EvalResult) -> Table:
    """The per-repeat evaluation counts as a rich table."""
    table = Table(title=title)
    for col in ("repeat", "episodes", "success", "collision", "timeout", "success %", "Wilson 95%"):
        table.add_column(col, justify="right")
    for r in result.repeats.itertuples():
        table.add_row(str(r.repeat), str(r.episodes), str(r.successes), str(r.collisions),
                      str(r.timeouts), f"{r.success_rate:.1f}",
                      f"{r.wilson_low:.1f}-{r.wilson_high:.1f}")
    return table


def comparison_table(title: str, results: dict[str, EvalResult]) -> Table:
    """Mean success rate (and Wilson 95% bounds averaged over repeats) of several policies."""
    table = Table(title=title)
    for col in ("policy", "episodes", "success %", "Wilson 95%", "collision %", "timeout %"):
        table.add_column(col, justify="right")
    for name, res in results.items():
        r = res.repeats
        n = r.episodes.sum()
        table.add_row(name, str(n), f"{r.success_rate.mean():.1f}",
                      f"{r.wilson_low.mean():.1f}-{r.wilson_high.mean():.1f}",
                      f"{100 * r.collisions.sum() / n:.1f}", f"{100 * r.timeouts.sum() / n:.1f}")
    return table


def train_command(
    study: Path = typer.Argument(..., help="Study YAML; its `base:` config is trained."),
    out: Path = typer.Option(..., "--out", help="Folder for the log, policy and eval.csv."),
    set_options: list[str] = typer.Option([], "--set", help=SET_HELP),
    seed: int | None = typer.Option(None, "--seed", help="Training seed (default: the study's)."),
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted run in --out."),
    baselines: bool = typer.Option(True, "--baselines/--no-baselines",
                                   help="Also evaluate the DWA and oracle planners."),
) -> None:
    """Train one agent with the study's base config and evaluate it (docs/reward.md)."""
    from agent.baselines import BASELINES, evaluate_baseline
    from agent.train import train

    config = load_train_config(study, set_options, seed)
    console = Console()
    with progress_bar(console) as progress:
        update = rich_progress(progress)
        result = train(config, out, resume=resume, progress=update)

        def under(name: str) -> ProgressFn:  # a baseline's progress, shown under its name
            return lambda _, done, total: update(name, done, total)

        others = {name: evaluate_baseline(name, config, progress=under(name))
                  for name in (BASELINES if baselines else ())}
    evaluation = result.evaluation
    console.print(eval_table(f"{config.scenario.eval}: greedy policy, seed {config.seed}",
                             evaluation))
    console.print(evaluation.summary())
    for row in result.probes.itertuples():
        console.print(f"probe {row.probe}, {row.scenario} (repeat {row.repeat}): success "
                      f"{row.success_rate:.1f}% [{row.wilson_low:.1f}, {row.wilson_high:.1f}]",
                      highlight=False)
    for name, res in others.items():
        res.write(out / "baselines" / name)
    if others:
        console.print(comparison_table(f"{config.scenario.eval}: agent and baselines",
                                       {"agent": evaluation, **others}))
    console.print(f"wrote {out}/eval.csv, train_log.csv, learning_curve.png, policy.pt, "
                  "config.yaml" + (", probes.csv" if config.probes else "")
                  + (", baselines/" if others else ""))


def baseline_command(
    name: str = typer.Argument(..., help="dwa (Dynamic Window Approach) or oracle "
                               "(privileged planner)."),
    scenario: str | None = typer.Option(None, "--scenario", help=SCENARIO_HELP),
    study: Path | None = typer.Option(None, "--study", help="Study YAML whose `base:` config "
                                      "to use."),
    set_options: list[str] = typer.Option([], "--set", help=SET_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
    out: Path | None = typer.Option(None, "--out", help="Write eval.csv and episodes.csv here."),
) -> None:
    """Evaluate a planner with the agent's evaluation protocol on a scenario."""
    from agent.baselines import evaluate_baseline

    config = (load_train_config(study, set_options, seed) if study
              else resolve_config(None, overrides(set_options, seed), source="--set"))
    console = Console()
    with progress_bar(console) as progress:
        result = evaluate_baseline(name, config, scenario, progress=rich_progress(progress))
    if out:
        result.write(out)
    console.print(eval_table(f"{scenario or config.scenario.eval}: {name}", result))
    console.print(result.summary())


def evaluate_command(
    run: Path = typer.Argument(..., help="A `doe train` output folder (policy.pt, config.yaml)."),
    suite: list[str] | None = typer.Argument(None, help="Scenarios to evaluate on, one after "
                                             "another (a suite): names or YAML files."),
    scenario: list[str] = typer.Option([], "--scenario", help="A scenario name or YAML file "
                                       "(repeatable; default: the run's scenario.eval)."),
    scenarios: bool = typer.Option(False, "--scenarios", help="The scenarios of a suite follow: "
                                   "`--scenarios A.yaml B.yaml ...` (the same as listing them "
                                   "after RUN)."),
    set_options: list[str] = typer.Option([], "--set", help="Override a config key, e.g. "
                                          "eval.episodes=200 (repeatable)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of the evaluation repeats "
                                    "(default: the run's seed)."),
    out: Path | None = typer.Option(None, "--out", help="Write eval.csv and episodes.csv here "
                                    "(a suite: one folder per scenario, and suite.csv)."),
) -> None:
    """Evaluate a trained policy with the protocol on any scenario, or on a suite of them: each
    world's success, SPL and BARN score, and the pooled figures."""
    from agent.evaluate import agent_policy, evaluate, suite_summary
    from agent.policy import load_policy
    from navdoe.atomic import write_with

    net, saved = load_policy(run)
    config = resolve_config(saved.model_dump(mode="json"), overrides(set_options, seed),
                            source="--set")
    worlds = [*scenario, *(suite or [])] or [config.scenario.eval]
    if scenarios and not suite:
        raise InputError("--scenarios", None, "scenario names or YAML files after it")
    console = Console()
    results: dict[str, EvalResult] = {}
    with progress_bar(console) as progress:
        act = agent_policy(net, config)
        for world in worlds:
            results[world] = evaluate(act, config, world, progress=rich_progress(progress))
    if len(results) == 1:
        (world, result), = results.items()
        if out:
            result.write(out)
        console.print(eval_table(f"{world}: {run}", result))
        console.print(result.summary())
        return
    summary = suite_summary(results)
    if out:
        for world, result in results.items():
            result.write(out / Path(world).stem)
        write_with(out / "suite.csv", lambda p: summary.to_csv(p, index=False))
    console.print(suite_table(f"suite of {len(results)} scenarios: {run}", summary))


def suite_table(title: str, summary: Any) -> Table:
    """A suite's summary (``agent.evaluate.suite_summary``) as a rich table."""
    table = Table(title=title)
    for col in ("scenario", "episodes", "success %", "Wilson 95%", "collision %", "timeout %",
                "SPL", "BARN score"):
        table.add_column(col, justify="right")
    for r in summary.itertuples():
        table.add_row(str(r.scenario), str(r.episodes), f"{r.success_rate:.1f}",
                      f"{r.wilson_low:.1f}-{r.wilson_high:.1f}",
                      f"{100 * r.collisions / r.episodes:.1f}",
                      f"{100 * r.timeouts / r.episodes:.1f}", f"{r.spl:.3f}", f"{r.barn_score:.3f}",
                      end_section=r.Index == len(summary) - 2)
    return table


def rollout_command(
    policy: str = typer.Argument(..., help="A `doe train` output folder (policy.pt), or dwa or "
                                 "oracle."),
    scenario: str | None = typer.Option(None, "--scenario", help=SCENARIO_HELP),
    out: Path = typer.Option(..., "--out", help="PNG of the trajectories."),
    gif: bool = typer.Option(False, "--gif", help="Also an animated GIF of the first episode, "
                             "beside the PNG (same name, .gif)."),
    episodes: int = typer.Option(1, "--episodes", min=1, help="Episodes to draw."),
    set_options: list[str] = typer.Option([], "--set", help=SET_HELP),
    seed: int | None = typer.Option(None, "--seed", help="Seed of the drawn episodes "
                                    "(default: the config's seed)."),
) -> None:
    """Roll a trained policy (or a planner) out on a scenario and draw its trajectories; under
    the map planner (`--set nav.planner=map`) also the map its first episode built, beside
    --out as NAME_map.png."""
    from agent.baselines import BASELINES
    from agent.evaluate import agent_policy
    from agent.policy import load_policy
    from agent.rollout import draw_rollouts, navigation_rollout, rollout

    if out.suffix.lower() != ".png":
        raise InputError("--out", None, f"a file name ending in .png (got {str(out)!r})")
    values = overrides(set_options, seed)
    if policy in BASELINES:
        config = resolve_config(None, values, source="--set")
        act = BASELINES[policy](config.env)
    else:
        net, saved = load_policy(policy)
        config = resolve_config(saved.model_dump(mode="json"), values, source="--set")
        act = agent_policy(net, config)
    scenario = scenario or config.scenario.eval
    recorded = rollout(act, config, scenario, episodes)
    gif_path = out.with_suffix(".gif") if gif else None
    draw_rollouts(recorded, scenario, out, gif_path, title=f"{scenario}: {policy}")
    written = [str(p) for p in (out, gif_path) if p is not None]
    if config.nav.planner != "none":
        map_png = out.with_name(f"{out.stem}_map.png")
        navigation_rollout(act, config, scenario, map_png, title=f"{scenario}: {policy}, map")
        written.append(str(map_png))
    outcomes = ", ".join(f"{e.outcome} in {len(e.rewards)} steps" for e in recorded)
    Console().print(f"wrote {' and '.join(written)}: {outcomes}")


def register(app: typer.Typer) -> None:
    """Add `train`, `evaluate`, `baseline` and `rollout` to the `doe` app."""
    app.command("train", epilog=CONFIG_KEYS)(train_command)
    app.command("baseline", epilog=CONFIG_KEYS)(baseline_command)
    app.command("evaluate", epilog=CONFIG_KEYS)(evaluate_command)
    app.command("rollout", epilog=CONFIG_KEYS)(rollout_command)
