"""`doe robot export|record|replay|node`: a trained policy on a TurtleBot3 through ROS 2."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console

from doe.cli.progress import progress_bar, rich_progress
from navdoe.errors import InputError

robot_app = typer.Typer(
    help="Sim-to-real: export a policy for the robot, record and replay ROS 2 bags, run the node.",
    no_args_is_help=True,
)
POLICY_HELP = "A `doe train --out` folder or a `doe robot export` folder."
STORAGE_HELP = "ROS 2 bag storage: mcap or sqlite3."


def parse_goal(text: str | None, flag: str = "--goal") -> tuple[float, float] | None:
    """``"X,Y"`` (metres) as a point; None stays None."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        raise InputError(flag, None, f"X,Y in metres, for example 1.5,0.5 (got {text!r})") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(flag, None, f"finite X,Y in metres (got {text!r})")
    return x, y


def _sector(degrees: float | None) -> float | None:
    if degrees is None:
        return None
    if not degrees > 0:
        raise InputError("--sector", None, f"a positive angle in degrees (got {degrees})")
    return math.radians(degrees)


@robot_app.command("export")
def export_command(
    policy: Path = typer.Argument(..., help=POLICY_HELP),
    out: Path = typer.Option(..., "--out", help="Folder to write the exported policy into."),
    onnx: bool = typer.Option(
        True, "--onnx/--no-onnx", help="Also write policy.onnx (needs onnx)."
    ),
) -> None:
    """Export a policy for the robot: numpy weights, ONNX, metadata.json and the runtime modules."""
    from robot.export import export

    written = export(policy, out, with_onnx=onnx)
    names = sorted({p.relative_to(out).parts[0] for p in written})
    Console().print(f"wrote {out}: {', '.join(names)}")


@robot_app.command("record")
def record_command(
    policy: Path = typer.Argument(..., help=POLICY_HELP),
    out: Path = typer.Option(..., "--out", help="The ROS 2 bag (a folder) to create."),
    scenario: str = typer.Option(
        None,
        "--scenario",
        help="Scenario name or YAML file (default: the policy's evaluation scenario).",
    ),
    storage: str = typer.Option("mcap", "--storage", help=STORAGE_HELP),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the episode (obstacles' draws)."),
    max_steps: int = typer.Option(
        None, "--max-steps", min=1, help="Step limit (default: the policy's)."
    ),
) -> None:
    """Roll a policy out in the simulator and record /scan, /odom, /tf, /goal_pose, /cmd_vel."""
    from robot.record import record

    console = Console()
    with progress_bar(console) as progress:
        res = record(policy, out, scenario, storage, seed, max_steps, rich_progress(progress))
    console.print(f"wrote {out}: {res.scenario}, {res.outcome} after {len(res.actions)} steps")


@robot_app.command("replay")
def replay_command(
    bag: Path = typer.Argument(..., help="A ROS 1 (.bag) or ROS 2 bag (folder, .mcap or .db3)."),
    policy: Path = typer.Option(..., "--policy", help=POLICY_HELP),
    out: Path = typer.Option(
        ..., "--out", help="CSV to write: one row per scan (time, action, v, w)."
    ),
    goal: str = typer.Option(
        None,
        "--goal",
        help="Goal X,Y (m) in the odometry frame (default: "
        "/goal_pose); without odometry the robot stays at the origin.",
    ),
    scan_topic: str = typer.Option(None, "--scan-topic", help="LaserScan topic (default: /scan)."),
    odom_topic: str = typer.Option(None, "--odom-topic", help="Odometry topic (default: /odom)."),
    cmd_vel_topic: str = typer.Option(
        None, "--cmd-vel-topic", help="Recorded commands (default: /cmd_vel)."
    ),
    sector: float = typer.Option(
        None,
        "--sector",
        help="Degrees pooled around each beam (minimum range; default: one scan sample).",
    ),
    write_bag: Path = typer.Option(
        None, "--write-bag", help="Also write a ROS 2 copy of the bag with the policy's /cmd_vel."
    ),
    storage: str = typer.Option("mcap", "--storage", help=STORAGE_HELP + " (--write-bag)"),
    planner: str = typer.Option(
        None,
        "--planner",
        help="none | map: build a map from the scans at the odometry poses and send the policy "
        "waypoints along the path planned over it (default: the policy's nav.planner).",
    ),
    map_margin: float = typer.Option(
        None,
        "--map-margin",
        help="The map spans the square around the start and the goal, this far (m) beyond "
        "(default 2).",
    ),
    map_png: Path = typer.Option(
        None, "--map-png", help="Draw the map built, the odometry, the last plan (map planner)."
    ),
    scan_yaw: float = typer.Option(
        0.0,
        "--scan-yaw",
        help="Degrees from the robot's straight ahead to the scanner's x axis (180: mounted "
        "backwards, as the base_laser_link of the Neato bag's /tf_static).",
    ),
    shield: bool | None = typer.Option(
        None,
        "--shield/--no-shield",
        help="Put the collision shield between the policy and the commands: the policy's best "
        "action whose arc keeps clear of the scan (default: the policy's nav.shield); the CSV "
        "gets `shielded`, true where it replaced the policy's action.",
    ),
    scan_match: bool = typer.Option(
        False,
        "--scan-match/--no-scan-match",
        help="Correct the odometry by matching each scan to the one before (heading mostly): "
        "the map, the goal and the shield use the corrected pose; the CSV gets x, y, yaw.",
    ),
) -> None:
    """Run a policy on every LaserScan of a bag; compare with the recorded /cmd_vel."""
    from robot.replay import replay

    console = Console()
    with progress_bar(console) as progress:
        res = replay(
            bag,
            policy,
            out,
            parse_goal(goal),
            scan_topic,
            odom_topic,
            cmd_vel_topic,
            _sector(sector),
            write_bag,
            storage,
            rich_progress(progress),
            planner,
            map_png=map_png,
            scan_yaw=math.radians(scan_yaw),
            shield=shield,
            scan_match=scan_match,
            **({} if map_margin is None else {"map_margin": map_margin}),
        )
    stops = int((res.rows.action < 0).sum())
    overrides = (
        f", {int(res.rows.shielded.sum())} shield overrides" if "shielded" in res.rows else ""
    )
    console.print(
        f"wrote {out}: {len(res.rows)} scans of {res.scan_topic} "
        f"(odometry {res.odom_topic or 'none: robot at the origin'}), {stops} stops{overrides}"
    )
    if res.agreement is not None:
        assert res.cmd_topic is not None  # an agreement is measured against recorded commands
        console.print(res.agreement.summary(res.cmd_topic))
    if write_bag is not None:
        left = (
            f" (left out, unknown types: {', '.join(res.skipped_topics)})"
            if res.skipped_topics
            else ""
        )
        console.print(f"wrote {write_bag}{left}")
    if map_png is not None:
        console.print(f"wrote {map_png}")


@robot_app.command("node")
def node_command(
    policy: Path = typer.Argument(..., help=POLICY_HELP),
    goal: str = typer.Option(
        None, "--goal", help="Goal X,Y (m) in the odometry frame (default: wait for /goal_pose)."
    ),
    ros_args: list[str] = typer.Option(
        [],
        "--param",
        "-p",
        help="Another node parameter NAME:=VALUE (see robot/node.py), repeatable.",
    ),
) -> None:
    """Run the ROS 2 node (needs ROS 2 sourced): /scan + /odom + goal -> /cmd_vel."""
    from robot.export import load_policy_folder
    from robot.node import main

    point = parse_goal(goal)
    params = [f"policy:={policy}"] + (
        [f"goal_x:={point[0]}", f"goal_y:={point[1]}"] if point else []
    )
    argv = ["--ros-args"] + [a for p in params + list(ros_args) for a in ("-p", p)]
    main(argv, load=load_policy_folder)


def register(app: typer.Typer) -> None:
    """Add the `robot` command group to the `doe` app."""
    app.add_typer(robot_app, name="robot")
