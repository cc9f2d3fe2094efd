"""Places along the passages: resting points a given distance further along a robot's passage,
at a lateral offset, and the rows of a batch grouped by passage.

Geometry of the cave alone (its `locate`, `passages` and `floor_point`), so the simulation,
the policies and the env's observer all build hop targets the same way.
"""

from __future__ import annotations

import numpy as np


def along_passage(cave, positions: np.ndarray, delta_m: np.ndarray | float,
                  offset_m: np.ndarray | float = 0.0, radius_m: float = 0.15) -> np.ndarray:
    """Resting positions `delta_m` further along each robot's passage, at lateral `offset_m`.

    The station is clamped to the passage's ends. NaN rows where no floor is found there.
    """
    pos = np.asarray(positions, np.float64).reshape(-1, 3)
    station, _, passage = cave.locate(pos)
    return along_stations(cave, station, passage, delta_m, offset_m, radius_m)


def along_stations(cave, station: np.ndarray, passage: np.ndarray,
                   delta_m: np.ndarray | float, offset_m: np.ndarray | float = 0.0,
                   radius_m: float = 0.15) -> np.ndarray:
    """`along_passage` from already located points: `station` (m) on `passage` (as
    `cave.locate` gives them). Row by row the same, so callers that know where their robots
    stand need not locate them again."""
    station = np.asarray(station, np.float64).reshape(-1)
    delta = _per_row(delta_m, station.shape)
    offset = _per_row(offset_m, station.shape)
    out = np.full((station.size, 3), np.nan)
    for k, sel in passage_groups(passage):
        p = cave.passages[k]
        s = np.clip(station[sel] + delta[sel], p.station_m[0], p.station_m[-1])
        out[sel] = cave.floor_point(s, k, offset[sel])
    out[:, 2] += radius_m
    return out


def _per_row(value: np.ndarray | float, shape: tuple[int]) -> np.ndarray:
    """`value` as float64 of `shape`, as np.broadcast_to gives it (and refuses it), minus its
    cost where none is needed: several µs a call, and hop targets are built every step."""
    a = np.asarray(value, np.float64)
    if a.shape == shape:
        return a
    if a.ndim == 0:
        return np.full(shape, a)
    return np.broadcast_to(a, shape)


def passage_groups(passage: np.ndarray) -> list[tuple[int, np.ndarray | slice]]:
    """(passage, rows) for each passage in `passage` (N,): the rows as a mask, or as a slice
    of all of them when there is one passage (the usual case: no np.unique, no gathers)."""
    if passage.size and (passage == passage[0]).all():
        return [(int(passage[0]), slice(None))]
    return [(k, passage == k) for k in np.unique(passage).tolist()]

