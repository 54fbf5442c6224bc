"""`doe scenario list` and `doe scenario show`: look at the simulator's worlds."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from navdoe.errors import InputError

scenario_app = typer.Typer(
    help="List the scenarios and draw them (PNG) or an episode in one (GIF).", no_args_is_help=True
)


@scenario_app.command("list")
def list_command() -> None:
    """List the packaged scenarios with their obstacles and start/goal."""
    from sim import list_scenarios, load_scenario

    table = Table("name", "arena (m)", "static", "moving", "start", "goal", "description")
    for name in list_scenarios():
        sc = load_scenario(name)
        geo = sc.geometry
        table.add_row(
            name,
            f"{sc.width:g} x {sc.height:g}",
            str(len(geo.boxes) + len(geo.polygons) + len(geo.walls)),
            str(sc.moving.count),
            f"({sc.start[0]:g}, {sc.start[1]:g})",
            f"({sc.goal[0]:g}, {sc.goal[1]:g})",
            sc.description,
        )
    Console(emoji=False).print(table)


@scenario_app.command("show")
def show_command(
    name: str = typer.Argument(
        ..., help="A scenario name (see `doe scenario list`) or a YAML file."
    ),
    out: Path | None = typer.Option(None, "--out", help="PNG to write (default: NAME.png)."),
    gif: bool = typer.Option(False, "--gif", help="Also an animated GIF of one episode, beside "
                             "the PNG (same name, .gif)."),
    seed: int = typer.Option(
        0, "--seed", help="Seed of the episode (obstacles' phases and speeds)."
    ),
    every: int = typer.Option(1, "--every", min=1, help="GIF: draw every k-th step."),
) -> None:
    """Draw a scenario as a PNG; --gif adds an episode of a goal-seeking robot (on the PNG too)."""
    from rich.progress import Progress

    from sim import NavEnv, load_scenario, render
    from sim.episode import record_episode, toward_goal

    out = out or Path(f"{Path(name).stem}.png")
    if out.suffix.lower() != ".png":
        raise InputError("--out", None, f"a file name ending in .png (got {str(out)!r})")
    scenario = load_scenario(name)
    console = Console(emoji=False)
    trajectories = []
    if gif:
        gif_path = out.with_suffix(".gif")
        env = NavEnv(scenario, config={"random_start": False})  # from the scenario start
        episode = record_episode(env, toward_goal(env), seed=seed)
        trajectories = [episode.poses]
        with Progress(console=console, transient=True) as progress:
            task = progress.add_task(f"GIF of {scenario.name}", total=None)
            render.episode_gif(
                scenario,
                gif_path,
                episode.poses,
                episode.obstacle_positions,
                episode.ranges,
                fps=8.0,
                every=every,
                on_frame=lambda done, total: progress.update(task, completed=done, total=total),
            )
        console.print(f"wrote {gif_path} ({len(episode.rewards)} steps, {episode.outcome})")
    render.scenario_png(scenario, out, trajectories)
    console.print(f"wrote {out}")


def register(app: typer.Typer) -> None:
    """Add the `scenario` command group to the `doe` app."""
    app.add_typer(scenario_app, name="scenario")
