"""The paper's operation as one scripted team: the bucket brigade.

Everyone descends the skylight. Base 1 holds its foot (a fixed node of the world). The relays
spread out to the slots of the relay chain the cave needs (`radio.relays.plan_relays`: within
range and in line of sight of each other, so bends take more of them), each hopping along the
passage. The explorer maps: it moves from panorama stop to panorama stop (`StopPlanner`: about
every 2R on a tube the camera range spans, closer where it does not), and never hops to where it
would lose its radio path to Base 0: it waits for the next relay instead. Its images flow home
through the chain. When a relay fails the others close ranks toward the base (a failed relay is
replaced by the next one out); when the explorer fails the outermost relay takes over.
"""

from __future__ import annotations

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.policies.chain import ARRIVE_M, chain_slots, toward
from caveswarm.policies.moves import PaperStops, StopPlanner, sweep_key
from caveswarm.sim.actions import Act, Actions, kind_in
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

# Hops are at most this long (m): the paper's relay spacing, so hop costs match its t_h1.
MAX_HOP_M = 30.0
WAIT_S = 10.0
# A robot that has moved this often toward one goal without reaching it gives that goal up.
MAX_MOVES_PER_GOAL = 8
# Below this much propellant a mapper stops mapping (a few short hops' worth) and relays.
MIN_MAPPING_FUEL_KG = 0.02


class BucketBrigade:
    name = "bucket_brigade"

    def __init__(self, stops: str = "coverage", max_hop_m: float = MAX_HOP_M):
        if stops not in ("coverage", "paper"):
            raise ConfigError("mission.policy_params.stops", stops,
                              "must be 'coverage' (map every target face) or 'paper' (every 2R)")
        if not 0.5 <= max_hop_m <= 200.0:
            raise ConfigError("mission.policy_params.max_hop_m", max_hop_m,
                              "must be in [0.5, 200] m")
        self.stops_mode = stops
        self.max_hop_m = max_hop_m
        self.finished = False

    def reset(self, world: World) -> None:
        chain = chain_slots(world)
        self.slot_passage, self.slot_station = chain.passage, chain.station_m
        self.slot_point = chain.point
        # Robots beyond the chain's slots are mappers (at least one: the explorer); each maps
        # its own stretch of the sweep, a share of equal target area.
        n_map = max(1, world.n - len(self.slot_station))
        self.mappers = list(range(world.n - n_map, world.n))
        self.first_mapper = self.mappers[0]
        self.plans = self._plans(world, n_map)
        self.assign = {m: k for k, m in enumerate(self.mappers)}
        self.queue: list[int] = []
        self.gave_up: set[tuple[int, int]] = set()
        self.retired: set[int] = set()
        self.moves = np.zeros(world.n, np.int64)  # hops and travels toward the current goal
        self.stop: dict[int, tuple[int, np.ndarray] | None] = dict.fromkeys(self.mappers)
        self.hop_cap = np.full(world.n, self.max_hop_m)
        self.last_order = np.full(world.n, Act.NONE, np.int64)
        self.last_pos = world.pos.copy()
        self.finished = False

    def _plans(self, world: World, n: int) -> list:
        if self.stops_mode == "paper":
            stops = PaperStops(world)
            chunks = np.array_split(np.arange(len(stops.stops)), n)
            return [PaperStops(world, [stops.stops[k] for k in c]) for c in chunks]
        if n == 1:
            return [StopPlanner(world)]
        key = sweep_key(world)
        edges = np.quantile(key[world.target_mask], np.linspace(0.0, 1.0, n + 1))
        edges[-1] += 1.0
        return [StopPlanner(world, (key >= edges[k]) & (key < edges[k + 1])) for k in range(n)]

    @property
    def explorer(self) -> int:
        """The first mapper (the only one in the paper's team), or the first one there was."""
        return self.mappers[0] if self.mappers else self.first_mapper

    # -- roles -----------------------------------------------------------------------------
    def _roles(self, world: World) -> dict[int, int]:
        """Slot of every alive relay: contiguous from the base, in robot order. A failed
        mapper's stretch goes back to the queue; with no mapper left, the outermost relay
        becomes one."""
        alive = world.status != FAILED
        # A mapper out of propellant can still relay: it hands its stretch back.
        spent = world.fuel_limited & ((world.fuel_kg < MIN_MAPPING_FUEL_KG) | np.array(
            [r == "not_enough_propellant" for r in world.last_refusal]))
        for m in [m for m in self.mappers if not alive[m] or spent[m]]:
            self.mappers.remove(m)
            self.retired.add(m)
            k = self.assign.pop(m, None)
            if k is not None:
                self.queue.append(k)
        relays = [int(i) for i in np.flatnonzero(alive) if i not in self.mappers]
        fresh = [i for i in relays if not spent[i] and i not in self.retired]
        if not self.mappers and fresh and self.queue:
            promoted = fresh[-1]  # the outermost relay with propellant left
            relays.remove(promoted)
            self.mappers.append(promoted)
            self.stop[promoted] = None
        elif not self.mappers and not fresh:
            self.queue.clear()  # nobody left who can map the rest
        for m in self.mappers:
            if m not in self.assign and self.queue:
                self.assign[m] = self.queue.pop(0)
        return {i: k for k, i in enumerate(relays[: len(self.slot_station)])}

    # -- decisions -------------------------------------------------------------------------
    def act(self, world: World) -> Actions:
        actions = Actions.none(world.n)
        free = world.free
        refused = free & kind_in(self.last_order, Act.HOP, Act.TRAVEL) & \
            (np.linalg.norm(world.pos - self.last_pos, axis=1) < 1e-9)
        self.hop_cap[refused] = np.maximum(self.hop_cap[refused] / 2.0, 1.0)
        moved = free & ~refused & kind_in(self.last_order, Act.HOP, Act.TRAVEL)
        self.hop_cap[moved] = self.max_hop_m

        descend = free & (world.status == STOWED)
        actions.set(np.flatnonzero(descend), Act.DESCEND)
        slots = self._roles(world)
        busy_relays = 0  # relays on their way to a slot (or still descending)
        relay = np.array(list(slots), np.int64)
        slot = np.array(list(slots.values()), np.int64)
        arrived = np.zeros(world.n, bool)
        if relay.size:
            arrived[relay] = np.linalg.norm(world.pos[relay] - self.slot_point[slot],
                                            axis=1) < ARRIVE_M
        self.moves[arrived] = 0
        for i, k in slots.items():
            if free[i] and not arrived[i] and self.moves[i] > MAX_MOVES_PER_GOAL:
                self.gave_up.add((i, k))  # flying about without getting there
            if world.last_refusal[i] == "not_enough_propellant":
                self.gave_up.add((i, k))  # relays from where its propellant ran out
            if (arrived[i] or (i, k) in self.gave_up) and free[i]:
                continue  # in place (relaying needs no order), or cannot get there
            if not free[i] or world.status[i] != ACTIVE:
                busy_relays += world.status[i] != FAILED and not free[i]
                continue
            point = self.slot_point[k]
            far = np.linalg.norm(world.pos[i] - point) > self.hop_cap[i]
            if far and not refused[i]:
                actions.set(i, Act.TRAVEL, point)  # the whole way in one macro-action
                busy_relays += 1
                continue
            target = self._toward(world, i, int(self.slot_passage[k]), float(self.slot_station[k]),
                                  point)
            if target is None or (refused[i] and self.hop_cap[i] <= 1.0):
                if target is not None:
                    self.gave_up.add((i, k))  # even 1 m hops are refused: relay from here
                actions.set(i, Act.IDLE)
            else:
                actions.set(i, Act.HOP, target)
                busy_relays += 1
        mapping = False
        for m in self.mappers:
            if m not in self.assign:
                continue
            mapping = True
            if free[m] and world.status[m] == ACTIVE:
                self._explore(world, actions, m, stuck=refused[m] and self.hop_cap[m] <= 1.0,
                              relays_moving=busy_relays > 0)
        idle_mappers = all(free[m] or world.status[m] == FAILED for m in self.mappers)
        self.finished = not mapping and not self.queue and busy_relays == 0 and idle_mappers
        self.last_order = np.where(free, actions.kind, self.last_order)
        self.moves += free & kind_in(actions.kind, Act.HOP, Act.TRAVEL)
        self.last_pos = world.pos.copy()
        return actions

    def _explore(self, world: World, actions: Actions, e: int, stuck: bool,
                 relays_moving: bool) -> None:
        plan = self.plans[self.assign[e]]
        stuck = stuck or self.moves[e] > MAX_MOVES_PER_GOAL
        if self.last_order[e] == Act.PANORAMA or stuck:
            # Done there, or no way to get there (blocked, out of propellant): move on.
            if self.last_order[e] == Act.PANORAMA:
                plan.mark_done(world.pos[e])
            else:
                plan.give_up_stop()
            self.stop[e] = None
            self.hop_cap[e] = self.max_hop_m
            self.moves[e] = 0
        if self.stop.get(e) is None:
            self.stop[e] = plan.next_stop()
            if self.stop[e] is None:  # this stretch is done: take an orphaned one, if any
                del self.assign[e]
                if self.queue:
                    self.assign[e] = self.queue.pop(0)
                actions.set(e, Act.IDLE)
                return
        passage, point = self.stop[e]
        if np.linalg.norm(world.pos[e] - point) < 0.3:  # a stop need not be exact
            actions.set(e, Act.PANORAMA)
            return
        station = float(world.cave.locate(point[None])[0][0])
        refused = self.hop_cap[e] < self.max_hop_m  # the last move was refused: hop instead
        if np.linalg.norm(world.pos[e] - point) > self.hop_cap[e] and not refused and \
                self._stays_connected(world, e, point):
            actions.set(e, Act.TRAVEL, point)  # far but in reach of the chain: go in one go
            return
        target = self._toward(world, e, passage, station, point)
        if target is not None and self._stays_connected(world, e, target):
            actions.set(e, Act.HOP, target)
        elif relays_moving:
            actions.set(e, Act.HOLD, duration_s=WAIT_S)  # the next relay is on its way
        else:  # no relay will come: this stop is out of radio reach
            plan.give_up_stop()
            plan.mark_done(point)
            self.stop[e] = None
            actions.set(e, Act.IDLE)

    def _toward(self, world: World, i: int, passage: int, station: float,
                point: np.ndarray) -> np.ndarray | None:
        """The next hop target of robot i on its way to `point` (None: already there)."""
        return toward(world, i, passage, station, point, float(self.hop_cap[i]))

    def _stays_connected(self, world: World, e: int, target: np.ndarray) -> bool:
        """True if some other node with a route to Base 0 is within range and sight of target."""
        links, routes = world.links()
        nodes = world.node_positions
        ok = routes.reachable.copy()
        ok[e + 2] = False
        cand = np.flatnonzero(ok)
        d = np.linalg.norm(nodes[cand] - target, axis=1)
        near = cand[d <= world.scenario.radio.range_m * 0.98]
        if near.size == 0:
            return False
        blocked = world.cave.occluded(nodes[near], np.repeat(target[None], near.size, axis=0))
        return bool((~blocked).any())
