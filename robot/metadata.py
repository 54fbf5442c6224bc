"""``metadata.json`` of an exported policy: everything needed to rebuild its observation and act.

Example (the default TurtleBot3 setup, abridged)::

    {"format": "navdoe-policy", "version": 1,
     "observation": {"size": 27, "layout": [...], "beam_angles": [0.0, 0.2618, ...],
                     "range_min": 0.12, "range_max": 3.5, "goal_distance_max": 6.0},
     "actions": [[0.15, -1.5], [0.15, -0.75], ...],          # (v m/s, w rad/s), by index
     "limits": {"v_max": 0.22, "w_max": 2.84},                # TurtleBot3 Burger
     "control_period": 0.5, "goal_tolerance": 0.2, "robot_radius": 0.105,
     "network": {"layers": [27, 64, 64, 5], "activation": "relu"},
     "training": {"seed": 0, "scenario": {...}, "env": {...}, "reward": {...},
                  "nav": {"planner": "none", ...}}}

``observation.layout`` describes ``sim.observation``'s layout in words; ``format`` and
``version`` name it, so that a robot running older code refuses a policy with another layout.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from navdoe.atomic import write_text
from navdoe.errors import InputError

FORMAT = "navdoe-policy"
VERSION = 1
METADATA_FILE = "metadata.json"
OBSERVATION_LAYOUT = (
    (
        "[0, n_beams): range of beam i / range_max, beam i at beam_angles[i] rad counterclockwise "
        "from straight ahead; no return (inf, NaN, beyond range) reads 1.0"
    ),
    "n_beams: goal distance / goal_distance_max, clipped to [0, 1]",
    "n_beams + 1: sin(goal bearing), the bearing counterclockwise from straight ahead",
    "n_beams + 2: cos(goal bearing)",
)


@dataclass(frozen=True)
class PolicyMetadata:
    """What a policy needs on the robot. Angles in rad, distances in m, times in s."""

    beam_angles: tuple[float, ...]
    range_min: float
    range_max: float
    goal_distance_max: float
    actions: tuple[tuple[float, float], ...]
    v_max: float
    w_max: float
    control_period: float
    goal_tolerance: float
    robot_radius: float
    layers: tuple[int, ...]
    training: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def n_beams(self) -> int:
        return len(self.beam_angles)

    @property
    def obs_dim(self) -> int:
        return self.n_beams + 3

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (see the module docstring)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "observation": {
                "size": self.obs_dim,
                "layout": list(OBSERVATION_LAYOUT),
                "beam_angles": list(self.beam_angles),
                "range_min": self.range_min,
                "range_max": self.range_max,
                "goal_distance_max": self.goal_distance_max,
            },
            "actions": [list(a) for a in self.actions],
            "limits": {"v_max": self.v_max, "w_max": self.w_max},
            "control_period": self.control_period,
            "goal_tolerance": self.goal_tolerance,
            "robot_radius": self.robot_radius,
            "network": {"layers": list(self.layers), "activation": "relu"},
            "training": self.training,
        }

    @classmethod
    def from_dict(cls, data: Any, source: str | Path) -> PolicyMetadata:
        """Validate a JSON document; raises InputError naming ``source`` and the bad key."""
        if not isinstance(data, dict):
            raise InputError(source, None, "a JSON object written by `doe robot export`")
        if data.get("format") != FORMAT or data.get("version") != VERSION:
            raise InputError(
                source,
                "format",
                f"{FORMAT!r} version {VERSION} (got "
                f"{data.get('format')!r} version {data.get('version')!r}); "
                "export the policy again with this navdoe",
            )

        def number(key: str, positive: bool = True) -> float:
            value = _lookup(data, key, source)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise InputError(source, key, f"a finite number (got {value!r})")
            if positive and value <= 0:
                raise InputError(source, key, f"a positive number (got {value!r})")
            return float(value)

        def numbers(key: str, length: int | None = None) -> tuple[float, ...]:
            value = _lookup(data, key, source)
            ok = (
                isinstance(value, list)
                and (length is None or len(value) == length)
                and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in value
                )
            )
            if not ok or not value:
                size = f"{length} " if length else "a non-empty list of "
                raise InputError(source, key, f"{size}finite numbers (got {value!r})")
            return tuple(float(v) for v in value)

        actions = _lookup(data, "actions", source)
        if not isinstance(actions, list) or not actions:
            raise InputError(
                source, "actions", f"a non-empty list of [v, w] pairs (got {actions!r})"
            )
        meta = cls(
            beam_angles=numbers("observation.beam_angles"),
            range_min=number("observation.range_min"),
            range_max=number("observation.range_max"),
            goal_distance_max=number("observation.goal_distance_max"),
            actions=tuple(cast(tuple[float, float], numbers(f"actions.{i}", 2))  # two, checked
                          for i in range(len(actions))),
            v_max=number("limits.v_max"),
            w_max=number("limits.w_max"),
            control_period=number("control_period"),
            goal_tolerance=number("goal_tolerance"),
            robot_radius=number("robot_radius"),
            layers=tuple(int(v) for v in numbers("network.layers")),
            training=data.get("training") or {},
        )
        if meta.range_min >= meta.range_max:
            raise InputError(source, "observation.range_min", "less than observation.range_max")
        expected = (meta.obs_dim, len(meta.actions))
        if (meta.layers[0], meta.layers[-1]) != expected or len(meta.layers) < 2:
            raise InputError(
                source,
                "network.layers",
                f"from {expected[0]} inputs (n_beams + 3) to "
                f"{expected[1]} outputs (one per action) (got {list(meta.layers)})",
            )
        return meta

    def write(self, path: str | Path) -> None:
        """Write ``metadata.json`` atomically."""
        write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def read(cls, path: str | Path) -> PolicyMetadata:
        """Read and validate a ``metadata.json``."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise InputError(path, None, f"a readable JSON file ({err})") from None
        return cls.from_dict(data, path)


def _lookup(data: dict[str, Any], key: str, source: str | Path) -> Any:
    node: Any = data
    for part in key.split("."):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise InputError(source, key, "a value here (missing)")
    return node
