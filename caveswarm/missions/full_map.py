"""A full map within the propellant budget: the smallest team that reaches the coverage goal.

Table 4's question answered once propellant counts (docs/paper.md, "Table 4 with fuel"): the
bucket brigade maps every mappable face (`stops = "coverage"`) to the mission's coverage goal,
every robot carrying the scenario's propellant load (Table 1: 0.5 kg) and refused any burn it
cannot afford; the answer is the smallest team that reaches the goal, and its map time.

The search is the planner's (`missions.plan.smallest_team`, the one `caveswarm plan` runs): its
closed-form bounds first (one robot's propellant reach along the real centreline against the
distance the goal needs imaged, and the data against the radio's rate), so a cell no team can
map costs no mission; then bisection over simulated team sizes. This module only states the
full-map plan and turns the planner's result into one cell's figures.
"""

from __future__ import annotations

import math
from typing import Any

from caveswarm.config import Scenario

# What a full-map mission changes in a scenario: the coverage plan, propellant that limits.
FULL_MAP_OVERRIDES = {"team.propellant_limit": True}


def full_map_scenario(scenario: Scenario) -> Scenario:
    """The scenario with the full-map plan: coverage stops, propellant limiting."""
    params = dict(scenario.mission.policy_params)
    params["stops"] = "coverage"
    return scenario.with_overrides({**FULL_MAP_OVERRIDES, "mission.policy_params": params})


def full_map_search(
    scenario: Scenario, workers: int = 1, progress: bool = False, cave=None
) -> dict[str, Any]:
    """The smallest team that maps `scenario`'s coverage goal with the full-map plan, found by
    `missions.plan.smallest_team`, as one cell's figures: ``robots`` (None: no team up to the
    planner's bound), its ``map_time_s`` (NaN then), ``delivered_fraction`` (the best team run
    when none met the goal), the bounds (``chain_robots``, ``reach_m``, ``need_m``,
    ``reach_limit``), ``reason`` (the planner's words for why no team exists) and ``trials``
    ((robots, outcome, delivered, map time s) of every mission run, by team size, so the
    result does not depend on which worker finished first)."""
    from caveswarm.missions.plan import smallest_team

    sc = full_map_scenario(scenario)
    res = smallest_team(sc, workers=workers, progress=progress, cave=cave)
    check = res.checks[0]
    trials = sorted(res.trials, key=lambda t: t.n_robots)
    best = res.best
    return {
        "robots": None if best is None else best.n_robots,
        "chain_robots": check.chain_robots,
        "max_robots": res.max_robots,
        "goal_fraction": res.goal_fraction,
        "map_time_s": math.nan if best is None else best.map_time_s,
        "delivered_fraction": (
            best.delivered_fraction
            if best is not None
            else max((t.delivered_fraction for t in trials), default=math.nan)
        ),
        "fuel_used_kg": math.nan if best is None else best.fuel_used_kg,
        "propellant_kg": sc.team.propellant_kg,
        "reach_m": check.reach_m,
        "need_m": check.need_m,
        "reach_limit": check.reach_limit,
        "within_reach": check.within_reach,
        "reason": res.reason,
        "trials": [(t.n_robots, t.outcome, t.delivered_fraction, t.map_time_s) for t in trials],
    }
