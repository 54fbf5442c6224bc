"""Pictures of worlds: a scenario (PNG, optionally with trajectories), a frame, an episode (GIF).

Everything draws through :func:`draw`, so a scenario picture, ``NavEnv.render()`` and a GIF
frame look the same. Matplotlib is used through its Agg canvas (no pyplot, no display).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from navdoe.atomic import write_with
from sim.obstacles import BOUNCE
from sim.scenario import Scenario

WALL, OBSTACLE, MOVING, ROBOT, GOAL = "#333333", "#9a9a9a", "#d9822b", "#2b6cb0", "#2f9e44"
TRAJECTORY_COLORS = ("#2b6cb0", "#c92a2a", "#7048e8", "#0b7285", "#e8590c", "#5c940d")


def draw(
    ax: Axes,
    scenario: Scenario,
    obstacle_positions: np.ndarray | None = None,
    trajectories: Sequence[np.ndarray] = (),
    pose: np.ndarray | None = None,
    ranges: np.ndarray | None = None,
    robot_radius: float | None = None,
    goal_radius: float = 0.2,
) -> None:
    """Draw ``scenario`` on ``ax``: walls, static obstacles (an occupancy grid's occupied cells
    in grey), the moving obstacles' paths and discs (at ``obstacle_positions`` (M, 2), else at
    their paths' first points), start, goal (every pair's, numbered, where there are several),
    ``trajectories`` (each (T, 2) or (T, 3)), and the robot at ``pose`` with LiDAR ``ranges``."""
    sc, geo = scenario, scenario.geometry
    r = sc.robot_radius if robot_radius is None else robot_radius
    ax0, ay0, ax1, ay1 = sc.bounds
    ax.add_patch(Rectangle((ax0, ay0), sc.width, sc.height, fill=False, lw=3, ec=WALL, zorder=5))
    if geo.grid is not None:
        gx0, gy0, gx1, gy1 = geo.grid.bounds
        ax.imshow(np.where(geo.grid.occupied, 0.35, 1.0), cmap="gray", vmin=0, vmax=1,
                  origin="lower", extent=(gx0, gx1, gy0, gy1), interpolation="nearest",
                  zorder=0)  # fmt: skip
    for cx, cy, cr in geo.circles:
        ax.add_patch(Circle((cx, cy), cr, fc=OBSTACLE, ec=WALL, lw=1, zorder=2))
    for x0, y0, x1, y1 in geo.boxes:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc=OBSTACLE, ec=WALL, lw=1, zorder=2))
    for poly in geo.polygons:
        ax.add_patch(Polygon(poly, closed=True, fc=OBSTACLE, ec=WALL, lw=1, zorder=2))
    for wall in geo.walls:
        ax.plot(wall[:, 0], wall[:, 1], color=WALL, lw=2.5, solid_capstyle="round", zorder=2)
    mov = sc.moving
    for i in range(mov.count):
        if mov.kinds[i] == BOUNCE:
            x0, y0, x1, y1 = mov.region[i]
            rad = mov.radii[i]
            ax.add_patch(
                Rectangle(
                    (x0 - rad, y0 - rad),
                    x1 - x0 + 2 * rad,
                    y1 - y0 + 2 * rad,
                    fill=False,
                    ec=MOVING,
                    ls=":",
                    lw=1,
                    zorder=1,
                )
            )
        else:
            loop = np.vstack([mov.waypoints[i], mov.waypoints[i][:1]])
            ax.plot(loop[:, 0], loop[:, 1], color=MOVING, ls="--", lw=1, zorder=1)
    if mov.count:
        if obstacle_positions is None:
            obstacle_positions = np.where(
                (mov.kinds == BOUNCE)[:, None],
                0.5 * (mov.region[:, :2] + mov.region[:, 2:]),
                mov.waypoints[:, 0],
            )
        for (x, y), rad in zip(obstacle_positions, mov.radii, strict=True):
            ax.add_patch(Circle((x, y), rad, fc=MOVING, ec="#8a4b0f", lw=1, alpha=0.9, zorder=4))
    many = sc.pair_count > 1
    for k, ((sx, sy, _), (gx, gy)) in enumerate(zip(sc.starts, sc.goals, strict=True)):
        ax.add_patch(Circle((gx, gy), goal_radius, fc=GOAL, alpha=0.2, ec=GOAL, zorder=1))
        ax.plot([gx], [gy], marker="*", ms=8 if many else 14, color=GOAL, zorder=6)
        ax.add_patch(Circle((sx, sy), r, fill=False, ec=ROBOT, ls="--", lw=1, zorder=3))
        s_label, g_label = (f"S{k}", f"G{k}") if many else ("S", "G")
        size = 6 if many else 9
        ax.text(sx, sy - r - 0.04, s_label, ha="center", va="top", fontsize=size, color=ROBOT,
                zorder=6)  # fmt: skip
        ax.text(gx, gy - 0.24, g_label, ha="center", va="top", fontsize=size, color=GOAL,
                zorder=6)  # fmt: skip
    for k, traj in enumerate(trajectories):
        traj = np.asarray(traj)
        ax.plot(
            traj[:, 0],
            traj[:, 1],
            color=TRAJECTORY_COLORS[k % len(TRAJECTORY_COLORS)],
            lw=1.5,
            zorder=3,
        )
    if pose is not None:
        x, y, th = pose
        if ranges is not None:
            ang = th + np.arange(len(ranges)) * (2 * np.pi / len(ranges))
            ends = np.stack([x + ranges * np.cos(ang), y + ranges * np.sin(ang)], axis=1)
            for ex, ey in ends:
                ax.plot([x, ex], [y, ey], color="#e03131", lw=0.5, alpha=0.6, zorder=3)
        ax.add_patch(Circle((x, y), r, fc=ROBOT, ec="#1a4470", lw=1, zorder=5))
        ax.plot(
            [x, x + 1.6 * r * np.cos(th)],
            [y, y + 1.6 * r * np.sin(th)],
            color="white",
            lw=1.5,
            zorder=6,
        )
    ax.set_xlim(ax0 - 0.05, ax1 + 0.05)
    ax.set_ylim(ay0 - 0.05, ay1 + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _figure(scenario: Scenario, width_in: float = 7.0) -> tuple[Figure, Axes]:
    fig = Figure(
        figsize=(width_in, width_in * (scenario.height + 0.6) / (scenario.width + 0.3)), dpi=100
    )
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _title(scenario: Scenario) -> str:
    geo = scenario.geometry
    n_static = len(geo.boxes) + len(geo.polygons) + len(geo.walls) + len(geo.circles)
    grid = "a map, " if geo.grid is not None else ""
    pairs = f", {scenario.pair_count} start-goal pairs" if scenario.pair_count > 1 else ""
    return f"{scenario.name}: {grid}{n_static} static, {scenario.moving.count} moving{pairs}"


def scenario_png(
    scenario: Scenario,
    path: str | Path,
    trajectories: Sequence[np.ndarray] = (),
    obstacle_positions: np.ndarray | None = None,
    title: str | None = None,
) -> None:
    """Write a PNG of ``scenario`` with optional ``trajectories`` (each (T, 2)), atomically."""
    fig, ax = _figure(scenario)
    draw(ax, scenario, obstacle_positions, trajectories)
    ax.set_title(title or _title(scenario), fontsize=10)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, format="png"))


def frame(
    scenario: Scenario,
    pose: np.ndarray,
    obstacle_positions: np.ndarray | None,
    trail: np.ndarray | None = None,
    ranges: np.ndarray | None = None,
    title: str | None = None,
    robot_radius: float | None = None,
    goal_radius: float = 0.2,
) -> np.ndarray:
    """One picture of a world as an (H, W, 3) uint8 array: robot at ``pose`` with its ``trail``."""
    fig, ax = _figure(scenario, width_in=6.0)
    trails = [] if trail is None or len(trail) < 2 else [trail]
    draw(ax, scenario, obstacle_positions, trails, pose, ranges, robot_radius, goal_radius)
    ax.set_title(title or scenario.name, fontsize=10)
    fig.tight_layout()
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)  # _figure gives every figure an Agg canvas
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def episode_gif(
    scenario: Scenario,
    path: str | Path,
    poses: np.ndarray,
    obstacle_positions: np.ndarray,
    ranges: np.ndarray | None = None,
    fps: float = 8.0,
    every: int = 1,
    on_frame: Callable[[int, int], None] | None = None,
) -> None:
    """Write an animated GIF of an episode: ``poses`` (T, 3), ``obstacle_positions`` (T, M, 2),
    optional ``ranges`` (T, B); every ``every``-th step (and the last) is a frame."""
    from PIL import Image

    steps = list(range(0, len(poses), every))
    if steps[-1] != len(poses) - 1:
        steps.append(len(poses) - 1)
    images = []
    for k, t in enumerate(steps):
        pic = frame(
            scenario,
            poses[t],
            obstacle_positions[t],
            poses[: t + 1, :2],
            None if ranges is None else ranges[t],
            title=f"{scenario.name}  t = {t}",
        )
        images.append(Image.fromarray(pic).quantize(colors=64))
        if on_frame is not None:
            on_frame(k + 1, len(steps))
    duration = int(1000 / fps)
    write_with(
        path,
        lambda tmp: images[0].save(
            tmp, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
        ),
    )


def navigation_png(
    scenario: Scenario,
    path: str | Path,
    occupied: np.ndarray,
    cell: float,
    trajectory: np.ndarray,
    plan: np.ndarray,
    waypoints: np.ndarray,
    collided: bool = False,
    title: str | None = None,
) -> None:
    """Write a PNG of a navigated episode: the occupancy map the robot built (``occupied`` (H, W)
    bool cells of ``cell`` metres), its last planned path ``plan`` (P, 2), the ``waypoints``
    (T, 2) it followed, its ``trajectory`` (T, 2) and, if it ``collided``, where."""
    fig, ax = _figure(scenario)
    draw(ax, scenario, None, [trajectory])
    x0, y0, x1, y1 = scenario.bounds
    _draw_plan(ax, occupied, cell, (x0, y0), plan)
    ax.scatter(waypoints[:, 0], waypoints[:, 1], s=6, color="#7048e8", zorder=6,
               label="waypoints")
    if collided:
        ax.scatter(trajectory[-1, 0], trajectory[-1, 1], s=120, marker="x", color="#c92a2a",
                   zorder=7, label="collision")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_xlim(x0 - 0.05, x1 + 0.05)
    ax.set_ylim(y0 - 0.05, y1 + 0.05)
    ax.set_title(title or f"{scenario.name}: map built online, plan and waypoints", fontsize=10)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, format="png"))


def odometry_map_png(
    path: str | Path,
    occupied: np.ndarray,
    cell: float,
    origin: tuple[float, float],
    trajectory: np.ndarray,
    plan: np.ndarray,
    goal: tuple[float, float],
    title: str,
    pose_source: str = "odometry",
) -> None:
    """Write a PNG of a map a robot built where no arena is known (a replayed bag): the occupied
    cells (``occupied`` (H, W) of ``cell`` metres, lower left corner at ``origin``), the
    trajectory (T, 2) of its poses (``pose_source``: what gave them), the last ``plan`` (P, 2)
    and the ``goal``."""
    h, w = occupied.shape
    fig = Figure(figsize=(7.0, 7.0 * h / w + 0.4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _draw_plan(ax, occupied, cell, origin, plan)
    ax.plot(trajectory[:, 0], trajectory[:, 1], color=ROBOT, lw=1.2, zorder=4, label=pose_source)
    ax.plot(*trajectory[0], marker="o", ms=6, color=ROBOT, zorder=6)
    ax.plot(*goal, marker="*", ms=14, color=GOAL, zorder=6, ls="", label="goal")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_xlim(origin[0], origin[0] + w * cell)
    ax.set_ylim(origin[1], origin[1] + h * cell)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, odometry frame)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, format="png"))


def _draw_plan(
    ax: Axes, occupied: np.ndarray, cell: float, origin: tuple[float, float], plan: np.ndarray
) -> None:
    """The occupied cells of a map (``occupied`` (H, W), lower left corner at ``origin``) and
    the last planned path ``plan`` (P, 2)."""
    h, w = occupied.shape
    cmap = np.zeros((h, w, 4))
    cmap[occupied] = (0.8, 0.1, 0.1, 0.45)
    x0, y0 = origin
    ax.imshow(cmap, origin="lower", extent=(x0, x0 + w * cell, y0, y0 + h * cell), zorder=3,
              interpolation="nearest")
    ax.plot(plan[:, 0], plan[:, 1], color=GOAL, lw=1.5, ls="--", zorder=6, label="last plan")
