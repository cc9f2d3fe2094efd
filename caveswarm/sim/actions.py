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
