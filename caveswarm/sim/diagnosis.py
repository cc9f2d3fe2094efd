"""Why a mission ended short of its goal: the limits it ran into, read off the finished world.

`diagnose(world)` names every limit that applies, most telling first:
- `propellant`: robots that ran out (an order refused for want of propellant, or less than
  a short hop's worth left), which ones and where;
- `radio`: data that never reached Base 0 because no radio route was left (Base 1 cut off
  from Base 0, or robots holding images out of reach of the chain);
- `time_limit`: the mission clock ran out;
- `failures`: robots lost to faults (random failures, hard landings);
and how far the team got: the farthest wall delivered and the farthest robot along the main
passage, against its length. A mission that reached its goal has no limits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from caveswarm.sim.world import FAILED, STOWED

# Below this share of a full load a robot counts as out of propellant (a tenth of a load is a
# few short hops: too little to image with and get anywhere).
LOW_FUEL_FRACTION = 0.1
_MAX_LISTED = 8


def diagnose(world, scenario_ref: str | None = None) -> dict[str, Any]:
    """The limits of a finished (or running) mission, as plain data (JSON-ready).

    Keys: `goal_reached` (bool), `limits` (list of {kind, text, ...}), `reach` (how far the
    team got), `text` (one paragraph for people), `suggest` (the `plan` command to run, or
    None when the goal was reached). `scenario_ref` is how the user named the scenario (a
    path or a name), for the suggestion.
    """
    sc = world.scenario
    goal = sc.mission.coverage_fraction
    reached = world.outcome == "complete" or world.delivered_fraction >= goal - 1e-12
    reach = _reach(world)
    limits: list[dict[str, Any]] = []
    if not reached:
        for found in (_propellant(world), _radio(world), _time(world), _failures(world)):
            if found is not None:
                limits.append(found)
        if not limits:
            limits.append(
                {
                    "kind": "plan",
                    "text": "the team's plan ended with walls left "
                    "that it found no way to image (no stop it could reach sees them)",
                }
            )
    ref = scenario_ref or sc.name
    suggest = None if reached else f"caveswarm plan {ref}"
    if reached:
        text = f"goal reached: {world.delivered_fraction:.1%} delivered (goal {goal:.0%})"
    else:
        why = "; ".join(lim["text"] for lim in limits)
        text = (
            f"short of the goal ({world.delivered_fraction:.1%} delivered of {goal:.0%}): "
            f"{why}. {reach['text']}. To find a team that reaches it: {suggest}"
        )
    return {
        "goal_reached": bool(reached),
        "limits": limits,
        "reach": reach,
        "text": text,
        "suggest": suggest,
    }


def _where(world, robots: np.ndarray) -> list[dict[str, Any]]:
    station, _, passage = world.cave.locate(world.pos[robots])
    return [
        {"robot": int(r), "passage": int(p), "station_m": round(float(s), 1)}
        for r, p, s in zip(robots, passage, station, strict=True)
    ]


def _listed(places: list[dict[str, Any]]) -> str:
    shown = ", ".join(
        f"{d['robot']} at {d['station_m']:.0f} m"
        + (f" of passage {d['passage']}" if d["passage"] else "")
        for d in places[:_MAX_LISTED]
    )
    more = len(places) - _MAX_LISTED
    return shown + (f" and {more} more" if more > 0 else "")


def _propellant(world) -> dict[str, Any] | None:
    if not world.fuel_limited:
        return None
    refused = {
        e.robot
        for e in world.log.select(outcome="refused")
        if e.detail.get("reason") in ("not_enough_propellant", "not enough propellant")
    }
    low = world.fuel_kg < LOW_FUEL_FRACTION * world.robot.propellant_kg
    dry = np.flatnonzero(low | np.isin(np.arange(world.n), sorted(refused)))
    dry = dry[world.status[dry] != FAILED]  # failed robots are counted under failures
    if dry.size == 0:
        return None
    places = _where(world, dry)
    return {
        "kind": "propellant",
        "robots": places,
        "text": f"out of propellant: {dry.size} of {world.n} robots (robot "
        f"{_listed(places)}), {world.robot.propellant_kg:g} kg each",
    }


def _radio(world) -> dict[str, Any] | None:
    _, routes = world.links()
    buffered = world.transport.buffered()
    stranded_nodes = np.flatnonzero((buffered > 0) & ~routes.reachable)
    base_cut = not bool(routes.reachable[1])
    if not base_cut and stranded_nodes.size == 0:
        return None
    out: dict[str, Any] = {
        "kind": "radio",
        "base1_cut_off": base_cut,
        "stranded_bytes": int(buffered[stranded_nodes].sum()),
    }
    parts = []
    if base_cut:
        d = float(np.linalg.norm(world.cave.base0 - world.cave.base1))
        parts.append(
            f"no radio route from Base 1 to Base 0 ({d:.0f} m apart, radio range "
            f"{world.scenario.radio.range_m:g} m)"
        )
    robots = stranded_nodes[stranded_nodes >= 2] - 2
    if robots.size:
        places = _where(world, robots)
        out["robots"] = places
        parts.append(
            f"{out['stranded_bytes'] / 1e6:,.1f} MB of images held by robots with no "
            f"radio route to Base 0 (robot {_listed(places)})"
        )
    out["text"] = "; ".join(parts)
    return out


def _time(world) -> dict[str, Any] | None:
    if world.outcome != "time_limit":
        return None
    limit = world.scenario.mission.time_limit_s
    return {
        "kind": "time_limit",
        "time_limit_s": limit,
        "text": f"the time limit ({limit / 3600:g} h) ran out",
    }


def _failures(world) -> dict[str, Any] | None:
    failed = world.log.select(action="robot", outcome="failed")
    if not failed:
        return None
    reasons: dict[str, int] = {}
    for e in failed:
        reasons[e.detail.get("reason", "failure")] = (
            reasons.get(e.detail.get("reason", "failure"), 0) + 1
        )
    robots = np.array(sorted({e.robot for e in failed}), np.int64)
    places = _where(world, robots)
    why = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))
    return {
        "kind": "failures",
        "robots": places,
        "reasons": reasons,
        "text": f"{robots.size} robots failed ({why}; robot {_listed(places)})",
    }


def _reach(world) -> dict[str, Any]:
    """How far along the main passage the delivered walls and the robots got."""
    cave = world.cave
    length = float(cave.passages[0].station_m[-1])
    ok = world.target_mask & (world.delivered_res <= world.res_target)
    wall = 0.0
    if ok.any():
        s, _, p = cave.locate(world.coverage.centroids[ok])
        wall = float(s[p == 0].max()) if (p == 0).any() else 0.0
    below = world.status != STOWED  # robots that went down the shaft (failed ones where they fell)
    robot = 0.0
    if below.any():
        s, _, p = cave.locate(world.pos[below])
        robot = float(s[p == 0].max()) if (p == 0).any() else 0.0
    return {
        "main_length_m": round(length, 1),
        "delivered_wall_m": round(max(wall, 0.0), 1),
        "farthest_robot_m": round(max(robot, 0.0), 1),
        "text": f"walls delivered out to {max(wall, 0.0):.0f} m of the main passage's "
        f"{length:.0f} m; the farthest robot reached {max(robot, 0.0):.0f} m",
    }
