"""What a World is built from, besides its scenario: the clock options, the cave, the team
size and the places the team works from (the resting lattice and the target wall)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from caveswarm.cave import Cave, generate, load_cave
from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.mapping.coverage import CoverageMap
from caveswarm.physics.body import MassBudget, SphereX
from caveswarm.radio.relays import plan_relays
from caveswarm.sim.reach import faces_seen_from, resting_lattice


@dataclass(frozen=True)
class WorldOptions:
    """Clock settings (s). `tick_s` switches to a fixed tick (for RL); `transport_step_s` is the
    longest interval the radio is advanced in one go, which is also the resolution of the
    delivery time; `idle_tick_s` is how far the clock moves when no robot is busy."""

    tick_s: float | None = None
    transport_step_s: float = 5.0
    idle_tick_s: float = 10.0
    descent_mode: str = "drop_and_brake"
    mid_course: bool = True
    travel_hop_m: float = 30.0


def build_cave(scenario: Scenario) -> Cave:
    """The scenario's cave: loaded from `cave.file`, or generated from its spec and seed."""
    if scenario.cave.file:
        return load_cave(scenario.cave.file)
    return generate(scenario.cave.spec(), scenario.seed)


def build_robot(team) -> SphereX:
    """The scenario's robot (`team` is its `team` section)."""
    try:
        return SphereX(budget=MassBudget(**team.budget), propellant=team.propellant,
                       propellant_kg=team.propellant_kg, **team.robot)  # fmt: skip
    except TypeError as exc:
        raise ConfigError("team.robot", sorted(team.robot), f"unknown field ({exc})") from None


def team_size(scenario: Scenario, cave: Cave) -> int:
    """Robots of the scenario, bases included: the number given, or (auto) the relay chain the
    cave needs at the radio's range plus one explorer beyond the last relay."""
    n = scenario.team.n_robots
    if n == "auto":
        n = plan_relays(cave, range_m=scenario.radio.range_m).n_robots
    if n < 3:
        raise ConfigError("team.n_robots", n, "must be >= 3 (Base 0, Base 1 and one mobile robot)")
    return int(n)


def mappable_faces(cave: Cave, coverage: CoverageMap, radius_m: float) -> np.ndarray:
    """Faces the rig could image at the target resolution from some resting place on the floor.

    The mission's coverage goal is a fraction of these: a wall farther than the camera range
    from every resting place, or outside every field of view from them, cannot be imaged at
    that resolution at all (in the paper's 4 m x 3 m tube at 5 mm^2/px the crown of the roof is
    such a wall). Geometry only (`sim.reach`); occlusion is left to the real images.
    """
    reach = coverage.range_m
    pts, tangents = rest_lattice(cave, coverage, radius_m)
    mask = np.zeros(coverage.n_faces, bool)
    mask[faces_seen_from(coverage.rig, reach, pts, tangents, coverage.centroids)] = True
    return mask


def rest_lattice(
    cave: Cave, coverage: CoverageMap, radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The resting places considered for panoramas: stations half the camera range apart (at
    most 2 m), five lateral offsets across the floor."""
    step = float(np.clip(coverage.range_m / 2.0, 0.25, 2.0))
    return resting_lattice(cave, radius_m, step, offsets_frac=(-1.0, -0.5, 0.0, 0.5, 1.0))
