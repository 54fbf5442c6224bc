"""`doe scenario list`, `show` and `import`: look at the simulator's worlds, bring your own."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import typer
from rich.console import Console
from rich.table import Table

from navdoe.errors import InputError

if TYPE_CHECKING:
    from sim.importing import ImportedWorld

scenario_app = typer.Typer(
    help="List the scenarios, draw them (PNG) or an episode in one (GIF), import a SLAM map or a "
    "Gazebo world.",
    no_args_is_help=True,
)
MAP_SUFFIXES, WORLD_SUFFIXES = (".yaml", ".yml"), (".world", ".sdf")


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
            str(len(geo.boxes) + len(geo.polygons) + len(geo.walls) + len(geo.circles))
            + (" + map" if geo.grid is not None else ""),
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


def _floats(text: str | None, flag: str, counts: tuple[int, ...]) -> list[float] | None:
    """``X,Y[,YAW]`` as floats (None for None), or an InputError naming the flag."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in counts:
        shape = " or ".join({2: "X,Y", 3: "X,Y,YAW"}[c] for c in counts)
        raise InputError(flag, None, f"{shape} in metres (and radians) (got {text!r})")
    return values


@scenario_app.command("import")
def import_command(
    source: Path = typer.Argument(..., help="A map_server map YAML (beside its PGM/PNG, as Nav2's "
                                  "map_saver writes it) or a Gazebo .world/.sdf file."),
    out: Path | None = typer.Option(None, "--out", help="The scenario YAML to write (default: "
                                    "NAME.yaml); its picture (.png) and a map's cells "
                                    "(.grid.png) go beside it, same stem."),
    name: str | None = typer.Option(None, "--name", help="The scenario's name (default: the "
                                    "file's stem, or its folder's for map.yaml)."),
    start: str | None = typer.Option(None, "--start", help="X,Y[,YAW] in the file's frame (as "
                                     "RViz shows it; m, rad; default yaw: facing the goal)."),
    goal: str | None = typer.Option(None, "--goal", help="X,Y in the file's frame (m)."),
    pairs: int = typer.Option(0, "--pairs", min=0, help="Draw N start-goal pairs in the free "
                              "space (with --start/--goal: that pair and N - 1 more); "
                              "evaluation episodes cycle over them."),
    min_distance: float = typer.Option(2.0, "--min-distance", min=0, help="--pairs: least "
                                       "straight-line distance between a start and its goal (m)."),
    max_route: float = typer.Option(13.2, "--max-route", min=0, help="--pairs: longest route "
                                    "(m; the default is 60 % of what 200 steps at 0.22 m/s "
                                    "drive)."),
    seed: int = typer.Option(0, "--seed", help="--pairs: the seed of the draw."),
    unknown: str = typer.Option("occupied", "--unknown", help="Map: unknown cells are "
                                "'occupied' (obstacles) or 'free'."),
    min_blob: int = typer.Option(0, "--min-blob", min=0, help="Map: drop groups of fewer "
                                 "occupied cells than this (scan noise)."),
    models: list[Path] = typer.Option([], "--models", help="Gazebo: a folder of models "
                                      "(model://NAME is DIR/NAME/model.sdf); repeatable."),
    z_range: str = typer.Option("0,0.2", "--z-range", help="Gazebo: LOW,HIGH (m), the heights "
                                "the robot meets; shapes outside are skipped."),
    margin: float = typer.Option(0.0, "--margin", min=0, help="Gazebo: free space added around "
                                 "the world's shapes (m)."),
) -> None:
    """Make a scenario of a SLAM map or a Gazebo world: its obstacles in its own frame, a start
    and a goal (or drawn pairs), validated for the robot; writes NAME.yaml, NAME.png and, for a
    map, NAME.grid.png."""
    from sim import importing

    if unknown not in ("occupied", "free"):
        raise InputError("--unknown", None, f"occupied or free (got {unknown!r})")
    start_xy = _floats(start, "--start", (2, 3))
    goal_xy = _floats(goal, "--goal", (2,))
    z = _floats(z_range, "--z-range", (2,))
    assert z is not None
    if not z[0] < z[1]:
        raise InputError("--z-range", None, f"LOW,HIGH with LOW < HIGH (got {z_range!r})")
    if (start_xy is None) != (goal_xy is None) or (start_xy is None and not pairs):
        raise InputError("--start", None, "--start X,Y and --goal X,Y, or --pairs N (or both)")
    suffix = source.suffix.lower()
    if suffix in MAP_SUFFIXES:
        world = importing.from_map(source, cast(Literal["occupied", "free"], unknown), min_blob,
                                   name)  # fmt: skip
    elif suffix in WORLD_SUFFIXES:
        world = importing.from_world(source, models, (z[0], z[1]), margin, name)
    else:
        raise InputError(source, None, "a map_server map (.yaml) or a Gazebo world (.world, "
                         ".sdf)")  # fmt: skip
    console = Console(emoji=False)
    for warning in world.warnings:
        console.print(f"[yellow]warning:[/] {warning}", highlight=False)
    name = name or world.name
    out = out or Path(f"{name}.yaml")
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise InputError("--out", None, f"a file name ending in .yaml (got {str(out)!r})")
    _write_import(world, name, out, start_xy, goal_xy, pairs, min_distance, max_route, seed,
                  console)  # fmt: skip


def _write_import(
    world: ImportedWorld,
    name: str,
    out: Path,
    start: list[float] | None,
    goal: list[float] | None,
    pairs: int,
    min_distance: float,
    max_route: float,
    seed: int,
    console: Console,
) -> None:
    """Draw the pairs, validate the scenario in a scratch folder beside ``out``, then move its
    files into place (nothing is written when it is refused)."""
    import shutil
    import tempfile

    from nav.pairs import draw_pairs
    from sim import importing, load_scenario, render
    from sim.config import RobotConfig

    radius = RobotConfig().radius
    for flag, p in (("--start", start), ("--goal", goal)):
        if p is not None:
            importing.check_route_point(world, flag, None, p)
    routes: list[dict[str, Any]] = []
    if pairs:
        routes = [{"start": start, "goal": goal}] if start is not None else []
        routes += draw_pairs(world.geometry, radius, pairs - len(routes), min_distance,
                             max_route, seed)  # fmt: skip
    grid_file = f"{out.stem}.grid.png"
    data = importing.scenario_data(world, name, start, goal, routes, grid_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=out.parent))
    try:
        files = importing.write_scenario(scratch / out.name, data, world)
        try:
            scenario = load_scenario(scratch / out.name, robot_radius=radius)
        except InputError as err:
            flag = {"start": "--start", "goal": "--goal"}.get(err.key or "", f"--pairs {err.key}")
            raise InputError(flag, None, err.expected) from None
        picture = scratch / f"{out.stem}.png"
        render.scenario_png(scenario, picture)
        for f in [*files, picture]:
            f.replace(out.parent / f.name)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    grid = f", {out.with_name(grid_file)}" if world.grid is not None else ""
    console.print(f"wrote {out} ({scenario.width:g} x {scenario.height:g} m from "
                  f"({scenario.origin[0]:g}, {scenario.origin[1]:g}), {scenario.pair_count} "
                  f"start-goal pair{'s' if scenario.pair_count > 1 else ''}), "
                  f"{out.with_suffix('.png')}{grid}")


def register(app: typer.Typer) -> None:
    """Add the `scenario` command group to the `doe` app."""
    app.add_typer(scenario_app, name="scenario")
