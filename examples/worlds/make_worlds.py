"""Write the Gazebo worlds of examples/worlds/ (the same files every time).

    .venv/bin/python examples/worlds/make_worlds.py

Three static worlds of boxes and cylinders, walled, for a TurtleBot3 Burger (0.105 m radius):

- ``pillar_field.world``: a 5 x 5 m room with 24 pillars (radius 0.08-0.15 m, at least 0.45 m
  apart between surfaces), placed at random from seed 7, in the manner of the BARN worlds;
- ``pillar_forest.world``: a 6 x 6 m room with 40 pillars at least 0.35 m apart (seed 8): gaps
  that leave the 0.21 m robot 7 cm a side;
- ``warehouse.world``: a 7 x 5 m hall with two rows of shelves, crates turned by 20-45 degrees
  and a line of support columns;
- ``office.world``: a 6 x 5 m floor split into three rooms by 0.1 m walls with 0.9 m doors,
  desks turned at angles, a round column and a pedestal bin.

Every model is ``<static>``, its collision a ``<box>`` or a ``<cylinder>``, its pose composed
of model, link and collision poses as Gazebo composes them (what ``doe scenario import`` reads).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
HEIGHT = 0.5  # m, every obstacle's height (the robot's LiDAR plane is at about 0.17 m)


def box(name: str, x: float, y: float, sx: float, sy: float, yaw: float = 0.0) -> str:
    """A static box model centred at (x, y), ``sx`` x ``sy`` m, turned by ``yaw``; its link and
    collision carry offsets of their own, so that the poses must be composed."""
    return (f'<model name="{name}"><static>true</static>'
            f"<pose>{x - 0.1:.4f} {y:.4f} 0 0 0 {yaw:.6f}</pose>"
            f'<link name="link"><pose>{0.1 * math.cos(-yaw):.6f} {0.1 * math.sin(-yaw):.6f} 0 0 0 0'
            f'</pose><collision name="collision"><pose>0 0 {HEIGHT / 2} 0 0 0</pose><geometry>'
            f"<box><size>{sx:.4f} {sy:.4f} {HEIGHT}</size></box></geometry></collision>"
            "</link></model>")  # fmt: skip


def cylinder(name: str, x: float, y: float, r: float) -> str:
    """A static upright cylinder of radius ``r`` at (x, y)."""
    return (f'<model name="{name}"><static>true</static><pose>{x:.4f} {y:.4f} {HEIGHT / 2} 0 0 0'
            f'</pose><link name="link"><collision name="collision"><geometry><cylinder>'
            f"<radius>{r:.4f}</radius><length>{HEIGHT}</length></cylinder></geometry></collision>"
            "</link></model>")  # fmt: skip


def walls(width: float, height: float, t: float = 0.1) -> list[str]:
    """Four walls enclosing [0, width] x [0, height] from outside."""
    return [box("wall_south", width / 2, -t / 2, width + 2 * t, t),
            box("wall_north", width / 2, height + t / 2, width + 2 * t, t),
            box("wall_west", -t / 2, height / 2, t, height),
            box("wall_east", width + t / 2, height / 2, t, height)]  # fmt: skip


def world(name: str, models: list[str]) -> str:
    ground = ("<include><uri>model://ground_plane</uri></include>"
              "<include><uri>model://sun</uri></include>")  # fmt: skip
    return f'<?xml version="1.0"?>\n<sdf version="1.6"><world name="{name}">{ground}' + "".join(
        models) + "</world></sdf>\n"


def pillars(name: str, size: float, count: int, gap: float, seed: int) -> str:
    """A ``size`` x ``size`` m room with ``count`` pillars (radius 0.08-0.15 m) at least ``gap``
    apart between surfaces, 0.5 m from the walls, placed at random from ``seed``."""
    rng = np.random.default_rng(seed)
    placed: list[tuple[float, float, float]] = []
    while len(placed) < count:
        r = float(rng.uniform(0.08, 0.15))
        x, y = rng.uniform(0.5 + r, size - 0.5 - r, 2)
        if all(math.hypot(x - a, y - b) > r + c + gap for a, b, c in placed):
            placed.append((float(x), float(y), r))
    return world(name, walls(size, size)
                 + [cylinder(f"pillar_{i}", *p) for i, p in enumerate(placed)])  # fmt: skip


def pillar_field() -> str:
    return pillars("pillar_field", 5.0, 24, 0.45, 7)


def pillar_forest() -> str:
    return pillars("pillar_forest", 6.0, 40, 0.35, 8)


def warehouse() -> str:
    models = walls(7.0, 5.0)
    for k, y in enumerate((1.4, 3.6)):
        models.append(box(f"shelf_{k}", 3.2, y, 3.0, 0.4))
    crates = ((5.6, 1.0, 0.5, 0.5, 30), (6.1, 2.5, 0.6, 0.4, 45), (5.4, 4.2, 0.5, 0.5, 20),
              (1.0, 2.5, 0.5, 0.4, 35))
    models += [box(f"crate_{k}", x, y, sx, sy, math.radians(a))
               for k, (x, y, sx, sy, a) in enumerate(crates)]  # fmt: skip
    models += [cylinder(f"column_{k}", x, 2.5, 0.12) for k, x in enumerate((2.4, 4.0))]
    return world("warehouse", models)


def office() -> str:
    models = walls(6.0, 5.0)
    # a wall at x = 2 with a door at y 3.0-3.9, and a wall at y = 2.5 from x 2 to 6 with a door
    # at x 4.0-4.9
    models += [box("wall_a1", 2.0, 1.5, 0.1, 3.0), box("wall_a2", 2.0, 4.45, 0.1, 1.1),
               box("wall_b1", 3.0, 2.5, 2.0, 0.1), box("wall_b2", 5.45, 2.5, 1.1, 0.1)]
    desks = ((0.9, 1.2, 1.0, 0.5, 15), (1.0, 3.8, 0.8, 0.5, -25), (4.2, 1.1, 1.2, 0.5, 10),
             (3.4, 4.0, 0.9, 0.5, 40))
    models += [box(f"desk_{k}", x, y, sx, sy, math.radians(a))
               for k, (x, y, sx, sy, a) in enumerate(desks)]  # fmt: skip
    models += [cylinder("column", 5.2, 4.0, 0.15), cylinder("bin", 0.4, 2.4, 0.12)]
    return world("office", models)


if __name__ == "__main__":
    for make in (pillar_field, pillar_forest, warehouse, office):
        (HERE / f"{make.__name__}.world").write_text(make())
        print(f"wrote {HERE / make.__name__}.world")
