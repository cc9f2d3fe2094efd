"""Places in the cave a World needs: the passage direction at a point (panoramas face along it)
and the foot of the shaft, where robots land from the rim and ascend from."""

from __future__ import annotations

import math

import numpy as np

from caveswarm.cave import Cave


def passage_tangent(cave: Cave, points: np.ndarray) -> np.ndarray:
    """Unit passage tangent (N, 3) of the passage nearest each point (N, 3)."""
    station, _, passage = cave.locate(points)
    out = np.zeros((len(points), 3))
    for k in np.unique(passage):
        sel = passage == k
        p = cave.passages[int(k)]
        i = np.clip(np.searchsorted(p.station_m, station[sel]), 0, len(p.station_m) - 1)
        out[sel] = p.tangent[i]
    return out


def foot_position(cave: Cave, radius_m: float, i: int) -> np.ndarray:
    """Where robot i lands at the foot of the shaft: on a ring of 8 places around Base 1, so
    robots do not stack, resting on the floor (Base 1 itself where the ring misses the floor)."""
    r = 0.5 * min(cave.spec.skylight_radius_m, 0.5 * cave.spec.width_m)
    a = 2.0 * math.pi * (i % 8) / 8.0
    xy = cave.base1[:2] + r * np.array([math.cos(a), math.sin(a)])
    z = cave.floor_z(xy[None])[0]
    if not np.isfinite(z):
        return cave.base1.copy()
    return np.array([xy[0], xy[1], z + radius_m])


def at_foot(cave: Cave, pos: np.ndarray) -> np.ndarray:
    """(N,) bool: are the points (N, 3) at the foot of the shaft (within the skylight's radius
    of Base 1, in plan)?"""
    d = np.linalg.norm(pos[:, :2] - cave.base1[:2], axis=1)
    return d <= cave.spec.skylight_radius_m
