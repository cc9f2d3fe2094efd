"""Macro-actions of a SphereX team: what each robot is told to do next, as arrays over robots."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import lru_cache

import numpy as np

from caveswarm.errors import ConfigError


class Act(IntEnum):
    """Action kinds. Durations come from the physics, except HOLD's, which the caller sets."""

    NONE = -1  # nothing new: a busy robot carries on, a free one stays free
    IDLE = 0  # free until the next moment anything happens in the world
    HOLD = 1  # stay and relay for `duration_s`
    HOP = 2  # ballistic hop to `target` (robot centre resting on the floor, m)
    PANORAMA = 3  # a full turret turn (60 s) plus the top camera
    DESCEND = 4  # from Base 0 on the rim down the skylight to its foot
    ASCEND = 5  # from the foot of the skylight up to Base 0
    TRAVEL = 6  # a route of hops along the passages to `target` (one macro-action)


ACT_NAMES = {a.value: a.name.lower() for a in Act}
_N_KINDS = max(a.value for a in Act) + 2  # kinds run from NONE = -1 without gaps


def kind_in(kind: np.ndarray, *kinds: Act) -> np.ndarray:
    """Elementwise `kind in kinds` for valid kinds, by table lookup (np.isin costs ten
    times more on a team-sized array, and this runs several times a step)."""
    return _kind_table(kinds)[kind + 1]


@lru_cache(maxsize=16)
def _kind_table(kinds: tuple[Act, ...]) -> np.ndarray:
    """(_N_KINDS,) bool, read-only: True at index k + 1 for each kind k in `kinds`."""
    table = np.zeros(_N_KINDS, bool)
    table[[int(k) + 1 for k in kinds]] = True
    table.flags.writeable = False
    return table


@dataclass
class Actions:
    """One order per robot (N rows): kind (N,) int, target (N, 3) m, duration_s (N,) s."""

    kind: np.ndarray
    target: np.ndarray
    duration_s: np.ndarray

    @classmethod
    def none(cls, n: int) -> Actions:
        return cls(np.full(n, -1, np.int64), np.full((n, 3), np.nan), np.zeros(n))  # NONE

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    def set(self, robots: np.ndarray | int, kind: Act, target: np.ndarray | None = None,
            duration_s: float | np.ndarray = 0.0) -> Actions:
        """Give `robots` the order `kind` (in place; returns self for chaining)."""
        idx = np.atleast_1d(np.asarray(robots, np.int64))
        self.kind[idx] = int(kind)
        if target is not None:
            self.target[idx] = np.asarray(target, np.float64).reshape(-1, 3)
        self.duration_s[idx] = duration_s
        return self

    def validate(self, n: int) -> None:
        """Shapes and kinds must fit a team of `n`; raises `ConfigError` naming the problem."""
        if self.kind.shape != (n,) or self.target.shape != (n, 3) or self.duration_s.shape != (n,):
            raise ConfigError("actions", (self.kind.shape, self.target.shape),
                              f"must hold one row per robot ({n})")
        bad = (self.kind < -1) | (self.kind > _N_KINDS - 2)  # outside NONE .. the last kind
        if bad.any():
            raise ConfigError("actions.kind", int(self.kind[bad][0]),
                              f"must be one of {sorted(a.value for a in Act)}")
        hop = kind_in(self.kind, Act.HOP, Act.TRAVEL)
        if hop.any() and not np.isfinite(self.target[hop]).all():
            raise ConfigError("actions.target", "NaN", "a hop needs a finite target")
        hold = self.kind == int(Act.HOLD)
        if hold.any() and not (np.isfinite(self.duration_s[hold]) & (self.duration_s[hold] > 0)
                               ).all():
            raise ConfigError("actions.duration_s", self.duration_s[hold].tolist(),
                              "a hold needs a finite duration > 0 s")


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

