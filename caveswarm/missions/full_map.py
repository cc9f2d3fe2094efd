"""A full map within the propellant budget: the smallest team that reaches the coverage goal.

Table 4's question answered once propellant counts (docs/paper.md, "Table 4 with fuel"): the
bucket brigade maps every mappable face (`stops = "coverage"`) to the mission's coverage goal,
every robot carrying the scenario's propellant load (Table 1: 0.5 kg) and refused any burn it
cannot afford; the answer is the smallest team that reaches the goal, and its map time.

`smallest_team(scenario)` searches team sizes by simulation. It is this module's own small
search, written to be replaced by the planner's (`caveswarm plan`'s `smallest_team`) once that
is available: callers use `team_search`, which points at it.

The search:
1. A bound first (no mission): one robot's propellant reach, flying relay-spacing hops from the
   foot of the shaft along the centreline (the hop planner in this cave, the robot's mass
   falling hop by hop), against the distance the goal needs imaged (the nearest goal fraction
   of the target wall, less one camera range). Robots cannot refuel, so no team reaches a goal
   beyond one robot's reach (with `confirm`, the eq. 7 team is run once to show what it gets).
2. Otherwise: the eq. 7 team (the relay chain plus one explorer), then larger teams, 2, 4, 8,
   ... robots more (extra robots are mappers sharing the sweep), until one meets the goal; then
   bisection between the largest that failed and the smallest that met it. If the eq. 7 team
   meets it, one robot fewer is tried (and bisection below, if that also meets it).
The search assumes a larger team never does worse; every mission run is in the result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from caveswarm.config import Scenario

# Team sizes are searched up to this many times the eq. 7 team (and at least 24 robots).
MAX_TEAM_FACTOR = 4
MIN_MAX_ROBOTS = 24
# What a full-map mission changes in a scenario: the coverage plan, propellant that limits.
FULL_MAP_OVERRIDES = {"team.propellant_limit": True}
# The reach bound shortens a refused hop down to this (m), as the teams do (`hop_cap`).
MIN_HOP_M = 1.0


@dataclass
class TeamSearch:
    """Result of a team-size search. ``best``: the smallest team's mission metrics (None: no
    team met the goal); ``trials``: every mission run, (robots, metrics), in run order;
    ``reach_m`` / ``need_m``: one robot's propellant reach and the distance the goal needs
    (m from the foot of the shaft); ``reason``: why no team exists (empty when one does)."""

    chain_robots: int
    goal_fraction: float
    reach_m: float
    need_m: float
    max_robots: int
    trials: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    best: dict[str, Any] | None = None
    reason: str = ""

    @property
    def robots(self) -> int | None:
        return None if self.best is None else int(self.best["robots"])


def full_map_scenario(scenario: Scenario) -> Scenario:
    """The scenario with the full-map plan: coverage stops, propellant limiting."""
    params = dict(scenario.mission.policy_params)
    params["stops"] = "coverage"
    return scenario.with_overrides({**FULL_MAP_OVERRIDES, "mission.policy_params": params})


def _met(m: dict[str, Any], goal: float) -> bool:
    return m["outcome"] == "complete" or m["delivered_fraction"] >= goal - 1e-12


def propellant_reach_m(world) -> float:
    """How far (m along the main passage from the foot of the shaft) one robot with a full load
    gets after the descent, in relay-spacing hops (30 m, `WorldOptions.travel_hop_m`) planned
    on the mesh, its mass falling hop by hop; a hop the planner refuses (a bend, a boulder) is
    halved, down to 1 m, as the teams do. An upper bound: mapping costs more."""
    from caveswarm.physics.skylight import skylight_descent
    from caveswarm.sim.routes import resting_point

    cave, robot = world.cave, world.robot
    depth = cave.base0[2] - cave.base1[2]
    fuel = float(robot.propellant_kg)
    fuel -= float(
        skylight_descent(
            np.array([depth]),
            world.g,
            fuel_kg=np.array([fuel]),
            robot=robot,
            mode=world.options.descent_mode,
        )["propellant_kg"][0]
    )
    s0 = float(cave.locate(cave.base1[None])[0][0])
    end = float(cave.passages[0].station_m[-1])
    full_step = step = world.options.travel_hop_m
    s, pos = s0, resting_point(cave, 0, s0, 0.0, robot.radius_m)
    while s < end - 1e-6 and fuel > 0.0:
        nxt = min(s + step, end)
        target = resting_point(cave, 0, nxt, 0.0, robot.radius_m)
        plan = world.plan_hops(pos[None], target[None], np.array([fuel]))
        cost = float(plan.propellant_kg[0])
        if not bool(plan.feasible[0]) or not np.isfinite(target).all():
            if step <= MIN_HOP_M:
                break  # not even a short hop gets past here
            step = max(step / 2.0, MIN_HOP_M)  # a bend or a boulder: shorter hops, as teams do
            continue
        if cost > fuel:
            break
        fuel -= cost
        s, pos, step = nxt, target, full_step
    return s - s0


def goal_distance_m(world) -> float:
    """Distance from the foot of the shaft (m along the passages) within which the nearest
    goal fraction of the target wall lies, less one camera range (a robot images that far)."""
    from caveswarm.policies.moves import sweep_key

    key = sweep_key(world)[world.target_mask]
    area = world.coverage.area_m2[world.target_mask]
    order = np.argsort(key)
    cum = np.cumsum(area[order])
    goal = world.scenario.mission.coverage_fraction
    k = int(np.searchsorted(cum, goal * cum[-1] - 1e-9))
    s0 = float(world.cave.locate(world.cave.base1[None])[0][0])
    reach = float(world.coverage.range_m)
    return max(float(key[order][min(k, key.size - 1)]) - s0 - reach, 0.0)


def smallest_team(
    scenario: Scenario,
    max_robots: int | None = None,
    explorer_metrics: bool = False,
    confirm: bool = False,
) -> TeamSearch:
    """The smallest team that meets `scenario`'s coverage goal, by simulation (module doc).
    `scenario` is run as given (use `full_map_scenario` for the full-map plan). `confirm`: run
    the eq. 7 team even when the propellant bound already rules every team out (a long
    mission: the team maps until its propellant is spent)."""
    from caveswarm.missions import run_mission
    from caveswarm.sim.world import World, build_cave, team_size

    cave = build_cave(scenario)
    chain = team_size(scenario.with_overrides({"team.n_robots": "auto"}), cave)
    probe = World(scenario.with_overrides({"team.n_robots": chain}), cave=cave)
    goal = scenario.mission.coverage_fraction
    out = TeamSearch(
        chain,
        goal,
        propellant_reach_m(probe),
        goal_distance_m(probe),
        max_robots or max(MAX_TEAM_FACTOR * chain, MIN_MAX_ROBOTS),
    )
    del probe
    runs: dict[int, dict[str, Any]] = {}

    def trial(n: int) -> bool:
        if n not in runs:
            sc = scenario.with_overrides({"team.n_robots": int(n)})
            runs[n] = run_mission(sc, explorer_metrics=explorer_metrics, cave=cave)
            out.trials.append((n, runs[n]))
        return _met(runs[n], goal)

    if out.reach_m < out.need_m:
        if confirm:
            trial(chain)
        out.reason = (
            f"one robot's propellant reaches {out.reach_m:.0f} m from the foot of the "
            f"shaft; the goal ({100 * goal:.0f} % of the wall) needs {out.need_m:.0f} m"
        )
        return out
    if trial(chain):
        hi, lo = chain, 2
        if chain > 3 and not trial(chain - 1):
            lo = chain - 1
        elif chain > 3:
            hi = chain - 1
    else:
        lo, hi, extra = chain, None, 2
        while hi is None:
            n = min(chain + extra, out.max_robots)
            if trial(n):
                hi = n
            elif n >= out.max_robots:
                out.reason = (
                    f"no team of up to {out.max_robots} robots met the goal (best "
                    f"{100 * max(m['delivered_fraction'] for m in runs.values()):.0f} "
                    "% of the wall)"
                )
                return out
            else:
                lo, extra = n, 2 * extra
    while hi - lo > 1:  # lo failed (or is below the smallest team), hi met the goal
        mid = (lo + hi) // 2
        if mid >= 3 and trial(mid):
            hi = mid
        else:
            lo = mid
    out.best = runs[hi]
    return out


team_search = smallest_team
"""The team-size search callers use: this module's own, until the planner's replaces it."""
