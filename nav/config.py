"""The navigator's settings (config keys ``nav.*``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt

from sim.config import StrictModel


class NavConfig(StrictModel):
    """The navigation stack around the learned local policy: ``planner: none`` hands the policy
    the goal (a reactive agent); ``planner: map`` plans over the occupancy map built online and
    hands it a waypoint ``lookahead`` metres along the path; ``shield`` vetoes the agent's
    actions whose arc would come too close to the scan."""

    planner: Literal["none", "map"] = Field("none", description="none | map")
    resolution: PositiveFloat = Field(0.1, description="cell size of the occupancy map (m)")
    lookahead: PositiveFloat = Field(
        0.8,
        description="waypoint distance along the path (m) for the agent (0.6-1 beat 0.4 in E2-4; "
        "DWA keeps its own 0.4: BENCHMARKS.md)",
    )
    replan_every: PositiveInt = Field(
        10, description="steps between replans (and at once when the path is blocked)"
    )
    replan_gap: PositiveInt = Field(
        1, description="least steps between replans for obstacles newly seen on the path"
    )
    clear_range: float = Field(
        1.5, ge=0, description="beams mark the cells they pass through free up to this range (m)"
    )
    moving_range: float = Field(
        1.5,
        ge=0,
        description="returns within this range (m) that moved since the scan two control periods "
        "before are mapped for that scan alone, so a walker leaves no trail to block plans "
        "(nav/moving.py; the simulator tracks a scan of shield_beams samples; 0: none)",
    )
    safety_margin: float = Field(
        0.3, ge=0, description="paths prefer this clearance beyond the robot's radius (m)"
    )
    safety_cost: float = Field(
        4.0, ge=0, description="extra cost per metre next to the radius, 0 at the margin"
    )
    shield: bool = Field(
        False,
        description="the agent's actions pass a collision shield: its best action among those "
        "whose arc stays clear of the scan, else of those held half as long, else a turn in "
        "place (agent/shield.py)",
    )
    shield_horizon: PositiveFloat = Field(
        1.25,
        description="seconds each action's arc is held for the shield's check (1.25 beat 1.0 "
        "with the moving discs of E2-4: BENCHMARKS.md)",
    )
    shield_beams: NonNegativeInt = Field(
        360,
        description="samples of the scan the simulator's shield checks where the policy's beams "
        "show an obstacle near (a real scanner's: the LDS-01 gives 360; 0: the policy's beams "
        "alone); on the robot the shield checks every sample of /scan",
    )
    foresight: bool = Field(
        True,
        description="the simulator's shield checks the arcs against where the scan's points "
        "will be, their motion tracked from the scan of the step before (nav/scan_motion.py; "
        "needs shield_beams > 0)",
    )
