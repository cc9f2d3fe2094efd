"""A classic coverage-driven baseline: every robot maps its own share, radio be damned.

The target wall is split by station into one region per robot; each robot sweeps its region
with the same stop planner as the bucket brigade's explorer, then hops back toward the skylight
until it has a radio path to Base 0 and its data has drained. There is no relay chain: data
only flows when the robots happen to be in range of each other, which is exactly what the
bucket brigade is there to fix.
"""

from __future__ import annotations

import numpy as np

from caveswarm.policies.moves import StopPlanner, sweep_key
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.routes import next_waypoint, resting_point
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

MAX_HOP_M = 30.0


class FrontierTeam:
    name = "frontier"

    def __init__(self, max_hop_m: float = MAX_HOP_M):
        self.max_hop_m = max_hop_m
        self.finished = False

    def reset(self, world: World) -> None:
        # One region per robot over the main-passage order of the faces (branches by junction).
        key = sweep_key(world)
        target_keys = np.sort(key[world.target_mask])
        edges = np.quantile(target_keys, np.linspace(0.0, 1.0, world.n + 1)) if \
            target_keys.size else np.zeros(world.n + 1)
        edges[-1] += 1.0
        self.planners = [StopPlanner(world, (key >= edges[k]) & (key < edges[k + 1]))
                         for k in range(world.n)]
        self.stop: list[tuple[int, np.ndarray] | None] = [None] * world.n
        self.mapped = np.zeros(world.n, bool)
        self.last_order = np.full(world.n, Act.NONE, np.int64)
        self.last_pos = world.pos.copy()
        self.finished = False

    def act(self, world: World) -> Actions:
        actions = Actions.none(world.n)
        free = world.free
        actions.set(np.flatnonzero(free & (world.status == STOWED)), Act.DESCEND)
        refused = free & (self.last_order == Act.HOP) & \
            (np.linalg.norm(world.pos - self.last_pos, axis=1) < 1e-9)
        connected = world.connected()
        buffered = world.transport.buffered()[2:]
        for i in np.flatnonzero(free & (world.status == ACTIVE)):
            plan = self.planners[i]
            if self.last_order[i] == Act.PANORAMA:
                plan.mark_done(world.pos[i])
                self.stop[i] = None
            elif refused[i]:
                plan.give_up_stop()
                self.stop[i] = None
            if self.stop[i] is None and not self.mapped[i]:
                self.stop[i] = plan.next_stop()
                self.mapped[i] = self.stop[i] is None
            if self.mapped[i]:  # region done: bring the data home
                if connected[i] or buffered[i] == 0 or refused[i]:
                    actions.set(i, Act.IDLE)
                else:
                    actions.set(i, Act.HOP, self._step(world, i, 0, 0.0))
                continue
            passage, point = self.stop[i]
            if np.linalg.norm(world.pos[i] - point) < 0.3:
                actions.set(i, Act.PANORAMA)
                continue
            s = float(world.cave.locate(point[None])[0][0])
            actions.set(i, Act.HOP, self._step(world, i, passage, s, point))
        alive = world.status != FAILED
        done = self.mapped | ~alive
        self.finished = bool(done.all() and (connected | (buffered == 0) | ~alive).all())
        self.last_order = np.where(free, actions.kind, self.last_order)
        self.last_pos = world.pos.copy()
        return actions

    def _step(self, world: World, i: int, passage: int, station: float,
              point: np.ndarray | None = None) -> np.ndarray:
        s, _, p = world.cave.locate(world.pos[i][None])
        if point is not None and int(p[0]) == passage and \
                np.linalg.norm(world.pos[i, :2] - point[:2]) <= self.max_hop_m:
            return point
        wp, ws = next_waypoint(world.cave, int(p[0]), float(s[0]), passage, station,
                               self.max_hop_m)
        return resting_point(world.cave, wp, ws, 0.0, world.robot.radius_m)
