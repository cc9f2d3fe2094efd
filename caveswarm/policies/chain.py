"""The relay chain a scripted team holds: slots on the floor, and how to hop toward a place.

Shared by the bucket brigade and the fuel-aware team. The slots are the relays of
`radio.relays.plan_relays` (in range and sight of each other, so bends take more of them),
moved slightly toward the base so that landing errors never stretch a link past the range
(`chain_slots`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from caveswarm.radio.relays import plan_relays
from caveswarm.sim.routes import is_clear, next_waypoint, resting_point

# Landing is not exact, and the relay chain of eq. 7 spaces relays at the full radio range: a
# chain shrunk by this much per link (m), with relays re-hopping until they stand within half of
# it of their slot, keeps every link inside the range.
SHRINK_PER_LINK_M = 0.1
ARRIVE_M = 0.5 * SHRINK_PER_LINK_M


@dataclass(frozen=True)
class ChainSlots:
    """K relay slots in chain order from Base 1: passage (K,), station_m (K,), point (K, 3)
    (a resting place on the floor), parent (K,): the slot each one hears, -1 for Base 1."""

    passage: np.ndarray
    station_m: np.ndarray
    point: np.ndarray
    parent: np.ndarray

    def __len__(self) -> int:
        return int(self.passage.size)


def chain_slots(world) -> ChainSlots:
    """The slots of the chain the world's cave needs at its radio range (shaft relays left out:
    robots cannot stand in a vertical shaft).

    Each slot is a resting place on the floor, taken in chain order (every slot after the one
    it hears): at the planned station, or as little nearer the base along its passage as makes
    the link to its (already placed) parent at most the range less SHRINK_PER_LINK_M and in
    line of sight between the robots' centres, where the antennas are. On a straight tube that
    is the plan shrunk by 0.1 m a link; at a bend it keeps the sight line the plan found,
    which a fixed shift of the stations could lose."""
    cave = world.cave
    plan = plan_relays(cave, range_m=world.scenario.radio.range_m)
    in_cave = plan.passage >= 0
    passage = plan.passage[in_cave].astype(int)
    station = plan.station_m[in_cave].copy()
    # Parents as indices among the slots kept (a shaft relay or a base: -1).
    index = np.full(plan.passage.size, -1)
    index[in_cave] = np.arange(int(in_cave.sum()))
    links = plan.links_to[in_cave]
    parent = np.where(links >= 0, index[np.maximum(links, 0)], -1)
    reach = world.scenario.radio.range_m - SHRINK_PER_LINK_M
    r = world.robot.radius_m
    point = np.zeros((passage.size, 3))
    for k in range(passage.size):  # plan order: a parent comes before the slots that hear it
        hears = cave.base1 if parent[k] < 0 else point[parent[k]]
        station[k], point[k] = _place(cave, int(passage[k]), float(station[k]), hears, reach, r)
    return ChainSlots(passage, station, point, parent)


def _place(
    cave, passage: int, station: float, hears: np.ndarray, reach: float, radius_m: float
) -> tuple[float, np.ndarray]:
    """(station, resting point) of a slot: the first, from `station` back toward the start
    of its passage in SHRINK_PER_LINK_M steps, where a robot rests clear of rock (not against
    the end wall), within `reach` of `hears` and in its sight, even when either robot lands
    `_JITTER_M` off its place (a grazing sight line broke earth_analogue's chain)."""
    start = float(cave.passages[passage].station_m[0])
    n = int(np.ceil(max(station - start, 0.0) / SHRINK_PER_LINK_M)) + 1
    for s in station - SHRINK_PER_LINK_M * np.arange(n):
        q = resting_point(cave, passage, float(s), 0.0, radius_m)
        if (
            np.isfinite(q).all()
            and np.linalg.norm(q - hears) <= reach + 1e-9
            and is_clear(cave, q[None], radius_m)[0]
            and not cave.occluded(*_jittered(q, hears)).any()
        ):
            return float(s), q
    return station, resting_point(cave, passage, station, 0.0, radius_m)


# Robots land within a few cm of a slot (they re-hop until within ARRIVE_M, or relay from
# where they are when that fails): a sight line must survive such a miss at either end.
_JITTER_M = 0.1
_JITTER = _JITTER_M * np.array(
    [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], np.float64
)


def _jittered(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment ends (36, 3) from every jittered copy of a to every one of b."""
    k = len(_JITTER)
    return np.repeat(a + _JITTER, k, axis=0), np.tile(b + _JITTER, (k, 1))


def toward(
    world, i: int, passage: int, station: float, point: np.ndarray, cap: float
) -> np.ndarray | None:
    """The next hop target (at most `cap` m on) of robot i on its way to `point` on `passage`
    at `station` (None: already there)."""
    pos = world.pos[i]
    if np.linalg.norm(pos - point) < ARRIVE_M:
        return None
    s, _, p = world.cave.locate(pos[None])
    if (
        int(p[0]) == passage
        and abs(float(s[0]) - station) <= cap
        and np.linalg.norm(pos[:2] - point[:2]) <= cap
    ):
        return point
    wp, ws = next_waypoint(world.cave, int(p[0]), float(s[0]), passage, station, cap)
    return resting_point(world.cave, wp, ws, 0.0, world.robot.radius_m)
