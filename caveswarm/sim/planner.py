"""`HopPlanner`: a world's mesh-checked hop planning, memoised, with hops queued ahead.

The planner (`Mobility.plan`, `physics.hop_planner.plan_hops`) is deterministic and plans each
row on its own from the cave, the robot, the start, the target and the propellant. So a plan can be
kept under those and handed out again bit for bit: a hop asked twice (an env's action mask,
then the order itself) is planned once. A planner call has a fixed cost that a batch shares,
so hops likely to be asked soon (an env's masks at the landing of a robot in flight) can be
queued with `plan_ahead` and are planned in the same batch as the next hops the memo lacks.
Neither the memo nor the queue changes a result; they change only when a hop is planned.

Worlds over one cave and robot may share the memo (`sharing_memo`): what it holds depends on
nothing else.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from caveswarm.physics.hop_plan import HopPlan

MEMO_ROWS = 4096  # hop plans remembered (about 1 kB each); the memo is dropped when full
MEMO_BATCH = 256  # larger batches (a team's travels) are planned without the memo


class HopPlanner:
    """Hop plans in one cave for one robot, memoised by (start, target, propellant)."""

    def __init__(self, mobility, cave, robot, g: float, config, memo: dict | None = None):
        self.mobility, self.cave, self.robot, self.g, self.config = mobility, cave, robot, g, config
        # (start, target, propellant) as bytes -> the plan's packed row (`HopPlan.packed`)
        self.memo: dict[bytes, np.ndarray] = {} if memo is None else memo
        self._ahead: dict[bytes, np.ndarray] = {}  # asked rows queued by `plan_ahead`

    def sharing_memo(self) -> HopPlanner:
        """A planner for another world of the same cave and robot: the same memo, its own
        (empty) queue."""
        return HopPlanner(self.mobility, self.cave, self.robot, self.g, self.config, self.memo)

    def _plan(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> HopPlan:
        return self.mobility.plan(self.cave, starts, ends, fuel_kg=fuel_kg, robot=self.robot,
                                  g=self.g, config=self.config)  # fmt: skip

    def plan(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> HopPlan:
        """Mesh-checked hops from `starts` to `ends` (K, 3) with `fuel_kg` (K,) on board. Only
        batches of at most MEMO_BATCH rows go through the memo; hops queued by `plan_ahead`
        are planned with the first ones the memo lacks."""
        fuel_kg = np.asarray(fuel_kg, np.float64)
        if len(starts) == 0 or len(starts) > MEMO_BATCH:
            return self._plan(starts, ends, fuel_kg)
        asked = np.concatenate((starts, ends, fuel_kg.reshape(-1, 1)), axis=1)  # (K, 7) keys
        keys = [row.tobytes() for row in asked]
        rows = [self.memo.get(k) for k in keys]
        # A hop asked twice in one batch is planned once.
        miss = {k: a for k, a, row in zip(keys, asked, rows, strict=True) if row is None}
        if miss:
            miss.update((k, a) for k, a in self._ahead.items() if k not in self.memo)
            self._ahead.clear()
            todo = np.stack(list(miss.values()))
            a, b, f = (np.ascontiguousarray(todo[:, c]) for c in (slice(0, 3), slice(3, 6), 6))
            new = self._plan(a, b, f)
            if len(self.memo) + len(miss) > MEMO_ROWS:
                self.memo.clear()
            for k, row in zip(miss, new.packed(), strict=True):
                self.memo[k] = row
            rows = [self.memo[k] if row is None else row for k, row in zip(keys, rows, strict=True)]
        return HopPlan.unpacked(np.array(rows))

    def plan_ahead(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> None:
        """Queue hops likely to be asked soon, to be planned with the next batch `plan` sends
        to the planner. At most MEMO_BATCH hops wait; more are planned when asked."""
        fuel = np.asarray(fuel_kg, np.float64).reshape(-1, 1)
        for a in np.concatenate((starts, ends, fuel), axis=1):
            if len(self._ahead) >= MEMO_BATCH:
                break
            k = a.tobytes()
            if k not in self.memo:
                self._ahead[k] = a


def subset_plan(plan: HopPlan, rows: np.ndarray) -> HopPlan:
    """Rows `rows` of a HopPlan (all its arrays share the first axis)."""
    return replace(plan, **{f.name: getattr(plan, f.name)[rows] for f in fields(plan)})


def legs_flown(ok: np.ndarray, spent_kg: np.ndarray, fuel_kg: float, fuel_limited: bool) -> int:
    """How many of a route's legs are flown: the leading legs that can be flown (`ok`) and,
    with the propellant limit, whose running propellant (`spent_kg`) the robot can afford."""
    if ok.size == 1:  # a lone hop: no running sums to take
        return int(bool(ok[0]) and (not fuel_limited or spent_kg[0] <= fuel_kg + 1e-12))
    good = np.cumprod(ok).astype(bool)
    if fuel_limited:
        good &= np.cumsum(spent_kg) <= fuel_kg + 1e-12
    return int(good.sum())
