"""Routes along the passages: how a robot gets from where it is to a place, hop by hop.

Robots follow passage centrelines in hops no longer than a cap (30 m, the paper's relay
spacing), through the junction when the goal is on another passage (branches leave the main
passage, number 0).
"""

from __future__ import annotations

import numpy as np

from caveswarm.cave import Cave

# Stations closer than this count as the same place (m).
ARRIVED_M = 0.3


def next_waypoint(cave: Cave, passage: int, station: float, goal_passage: int,
                  goal_station: float, max_hop_m: float) -> tuple[int, float]:
    """(passage, station) of the next hop toward a goal."""
    if passage == goal_passage:
        delta = float(np.clip(goal_station - station, -max_hop_m, max_hop_m))
        return passage, station + delta
    if passage != 0:  # leave the branch through its junction
        if station > ARRIVED_M:
            return passage, max(station - max_hop_m, 0.0)
        return 0, float(cave.passages[passage].junction_station_m)
    junction = float(cave.passages[goal_passage].junction_station_m)
    if abs(station - junction) > ARRIVED_M:
        return 0, station + float(np.clip(junction - station, -max_hop_m, max_hop_m))
    return goal_passage, min(max_hop_m, goal_station)


# A resting robot may come this close to rock (m) before it counts as overlapping it: the hop
# planner's own tolerance for a target on the floor (HopConfig.contact_tol_m).
CONTACT_TOL_M = 0.03
# Lateral steps tried, as fractions of the floor half width, when the asked point overlaps rock.
_SIDESTEPS = (0.25, -0.25, 0.5, -0.5, 0.75, -0.75)


def resting_point(cave: Cave, passage: int, station: float, offset_m: float,
                  radius_m: float) -> np.ndarray:
    """Centre of a robot resting on the floor at a station and lateral offset of a passage.

    Where a robot there would overlap rock (the flank of a boulder on the centreline, which
    the hop planner refuses as a landing), the nearest clear place across the passage at the
    same station is taken instead; if there is none, the asked point."""
    p = cave.passages[passage]
    s = float(np.clip(station, p.station_m[0], p.station_m[-1]))
    point = cave.floor_point(s, passage, offset_m)[0]
    point[2] += radius_m
    if not np.isfinite(point[2]) or is_clear(cave, point[None], radius_m)[0]:
        return point
    half = 0.5 * cave.spec.floor_fraction * float(np.interp(s, p.station_m, p.width_m))
    offsets = [offset_m + f * half for f in _SIDESTEPS if abs(offset_m + f * half) < half]
    if not offsets:
        return point
    alt = cave.floor_point(np.full(len(offsets), s), passage, np.array(offsets))
    alt[:, 2] += radius_m
    ok = np.isfinite(alt[:, 2])
    ok[ok] = is_clear(cave, alt[ok], radius_m)
    return alt[int(np.argmax(ok))] if ok.any() else point


def is_clear(cave: Cave, points: np.ndarray, radius_m: float) -> np.ndarray:
    """Robots resting at `points` (finite) keep clear of rock: as the hop planner asks."""
    need = radius_m - CONTACT_TOL_M
    return cave.clearance(points, upto=need) >= need - 1e-9


def route(cave: Cave, start: np.ndarray, goal: np.ndarray, max_hop_m: float,
          radius_m: float, max_legs: int = 10_000) -> np.ndarray:
    """Resting points (L, 3) of a route from `start` to `goal`: centreline waypoints at most
    `max_hop_m` apart, ending exactly at `goal`. Empty when start is already at the goal.

    A leg whose straight line (raised off the floor, where an arc flies) is blocked by the
    cave, as across a bend, is halved until it is clear (down to 1 m); the hop planner has the
    last word on every leg.
    """
    (s0, sg), _, (p0, pg) = cave.locate(np.stack([start, goal]))
    p, s = int(p0), float(s0)
    pg, sg = int(pg), float(sg)
    lift = np.array([0.0, 0.0, min(1.0, 0.3 * cave.spec.height_m)])
    points: list[np.ndarray] = []
    here = np.asarray(start, np.float64)
    for _ in range(max_legs):
        if pg == p and np.linalg.norm(here[:2] - goal[:2]) <= max_hop_m and \
                not cave.occluded((here + lift)[None], (goal + lift)[None])[0]:
            break
        cap = max_hop_m
        while True:
            q, t = next_waypoint(cave, p, s, pg, sg, cap)
            wp = resting_point(cave, q, t, 0.0, radius_m)
            if cap <= 1.0 or not cave.occluded((here + lift)[None], (wp + lift)[None])[0]:
                break
            cap /= 2.0
        if (q, t) == (p, s):
            break  # no progress possible: let the planner judge the last leg
        p, s = q, t
        if np.linalg.norm(wp - here) > 0.05:  # a junction switch is not a leg
            points.append(wp)
            here = wp
    if np.linalg.norm(here - goal) > 1e-9:
        points.append(np.asarray(goal, np.float64))
    return np.array(points).reshape(-1, 3)


def order_legs(cave: Cave, pos: np.ndarray, target: np.ndarray, travel: np.ndarray,
               max_hop_m: float, radius_m: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """The legs of R orders from `pos` (R, 3) to `target` (R, 3): a hop is one leg, a travel
    (`travel` True) its `route`. Returns the legs' starts and ends (L, 3), the order (row) of
    each leg (L,) and the number of legs of each order."""
    if not travel.any():  # hops only (the usual order): one leg each, from where it stands
        return pos, target, np.arange(len(pos)), [1] * len(pos)
    legs = [route(cave, p, t, max_hop_m, radius_m) if tr else t[None]
            for p, t, tr in zip(pos, target, travel, strict=True)]  # fmt: skip
    n_legs = [len(x) for x in legs]
    starts = np.concatenate([np.vstack([p[None], leg[:-1]]) for p, leg in zip(pos, legs,
                                                                          strict=True)])
    return starts, np.concatenate(legs), np.repeat(np.arange(len(pos)), n_legs), n_legs
