"""The world: a SphereX team in a cave, on an exact event-driven clock.

`World(scenario)` builds the cave, the team (structure of arrays over robots), the radio and the
coverage map. `step(actions)` starts the actions of free robots, advances the clock to the next
moment a robot becomes free (or by a fixed tick), moves data through the radio over that
interval, finishes actions that end, applies faults, and returns the events.

Radio nodes: 0 is Base 0 (on the rim of the skylight, the base station), 1 is Base 1 (at the
foot of the shaft, relaying to Base 0), 2 + i is mobile robot i. Of the scenario's `n_robots`
(the paper's count, eq. 7) two are the bases, which stay put; the rest are mobile.
Only data that reaches Base 0 counts as mapped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from itertools import accumulate

import numpy as np

from caveswarm.cave import Cave, generate, load_cave
from caveswarm.config import Scenario
from caveswarm.errors import CaveswarmError, ConfigError
from caveswarm.mapping.camera import SphereXRig
from caveswarm.mapping.coverage import CoverageMap
from caveswarm.physics.body import MassBudget, SphereX, gravity_mps2
from caveswarm.physics.hop_plan import HopPlan
from caveswarm.physics.mobility import get_mobility
from caveswarm.physics.skylight import skylight_ascent, skylight_descent
from caveswarm.radio.links import LosCache, make_link_model
from caveswarm.radio.network import Transport, routes_to_base, same_graph
from caveswarm.radio.relays import plan_relays
from caveswarm.sim.actions import ACT_NAMES, Act, Actions, kind_in
from caveswarm.sim.events import MISSION, EventLog
from caveswarm.sim.faults import draw_faults
from caveswarm.sim.reach import faces_seen_from, resting_lattice
from caveswarm.sim.routes import route

STOWED, ACTIVE, FAILED = 0, 1, 2
STATUS_NAMES = ("stowed", "active", "failed")
# What each robot is doing, for the time accounting (index into World.time_in_s columns).
ACTIVITIES = ("waiting", "idle", "holding", "hopping", "imaging", "descending", "ascending",
              "failed")
# Activity of a busy robot by its action kind (index = Act value); idle otherwise.
_ACTIVITY_OF = np.ones(max(a.value for a in Act) + 1, np.int64)
for _act, _activity in ((Act.HOLD, 2), (Act.HOP, 3), (Act.TRAVEL, 3), (Act.PANORAMA, 4),
                        (Act.DESCEND, 5), (Act.ASCEND, 6)):
    _ACTIVITY_OF[_act] = _activity
# Activity by (status, busy, action kind + 1), so the time accounting is one lookup: failed
# robots are "failed", busy ones do their action's activity, free ones wait on the surface
# (stowed) or idle below.
_ACTIVITY_BY_STATE = np.empty((3, 2, len(_ACTIVITY_OF) + 1), np.int64)
_ACTIVITY_BY_STATE[:, 0] = 1
_ACTIVITY_BY_STATE[STOWED, 0] = 0
_ACTIVITY_BY_STATE[:, 1, 0] = _ACTIVITY_OF[0]  # Act.NONE counts as IDLE
_ACTIVITY_BY_STATE[:, 1, 1:] = _ACTIVITY_OF
_ACTIVITY_BY_STATE[FAILED] = ACTIVITIES.index("failed")
_EPS_S = 1e-9
# Action kinds as plain ints for array work and loops: numpy compares with an IntEnum member
# (or a numpy integer with one) tens of times slower than with an int.
_IDLE, _HOLD, _PANORAMA, _DESCEND, _ASCEND = (int(a) for a in (Act.IDLE, Act.HOLD, Act.PANORAMA,
                                                                Act.DESCEND, Act.ASCEND))
_NONE, _HOP, _TRAVEL = int(Act.NONE), int(Act.HOP), int(Act.TRAVEL)
# Kinds (+ 1, as `kind_in` indexes them) of the actions that end somewhere else.
_MOVES = kind_in(np.arange(-1, max(a.value for a in Act) + 1), Act.HOP, Act.TRAVEL, Act.DESCEND,
                 Act.ASCEND)
_STREAMS = ("hops", "faults", "radio", "policy")
_PLAN_MEMO = 4096  # hop plans remembered (about 1 kB each)
_PLAN_MEMO_BATCH = 256  # larger batches (a team's travels) are planned without the memo


@dataclass(frozen=True)
class WorldOptions:
    """Clock settings (s). `tick_s` switches to a fixed tick (for RL); `transport_step_s` is the
    longest interval the radio is advanced in one go, which is also the resolution of the
    delivery time; `idle_tick_s` is how far the clock moves when no robot is busy."""

    tick_s: float | None = None
    transport_step_s: float = 5.0
    idle_tick_s: float = 10.0
    descent_mode: str = "drop_and_brake"
    mid_course: bool = True
    travel_hop_m: float = 30.0


def build_cave(scenario: Scenario) -> Cave:
    """The scenario's cave: loaded from `cave.file`, or generated from its spec and seed."""
    if scenario.cave.file:
        return load_cave(scenario.cave.file)
    return generate(scenario.cave.spec(), scenario.seed)


def team_size(scenario: Scenario, cave: Cave) -> int:
    """Robots of the scenario, bases included: the number given, or (auto) the relay chain the
    cave needs at the radio's range plus one explorer beyond the last relay."""
    n = scenario.team.n_robots
    if n == "auto":
        n = plan_relays(cave, range_m=scenario.radio.range_m).n_robots
    if n < 3:
        raise ConfigError("team.n_robots", n, "must be >= 3 (Base 0, Base 1 and one mobile robot)")
    return int(n)


class World:
    """State of one mission (see the module doc). All arrays are over the N mobile robots."""

    def __init__(self, scenario: Scenario, cave: Cave | None = None,
                 options: WorldOptions | None = None):
        self.scenario = scenario
        self.options = options or WorldOptions()
        self.cave = cave if cave is not None else build_cave(scenario)
        self.g = gravity_mps2(self.cave.spec.body)
        team = scenario.team
        try:
            self.robot = SphereX(budget=MassBudget(**team.budget), propellant=team.propellant,
                                 propellant_kg=team.propellant_kg, **team.robot)
        except TypeError as exc:
            raise ConfigError("team.robot", sorted(team.robot), f"unknown field ({exc})") from None
        self.mobility = get_mobility(team.mobility)  # how hops fly and land
        self.hop_config = self.mobility.hop_config
        self.n_total = team_size(scenario, self.cave)
        n = self.n = self.n_total - 2

        # Robot state (structure of arrays): everyone starts stowed at Base 0 on the rim.
        self.t = 0.0
        self.pos = np.tile(self.cave.base0, (n, 1))
        self.fuel_kg = np.full(n, self.robot.propellant_kg)
        self.status = np.full(n, STOWED, np.int64)
        self.radio_ok = np.ones(n, bool)
        self.busy_until = np.zeros(n)
        self.action = np.full(n, Act.IDLE, np.int64)
        self.action_start = np.zeros(n)
        self.pending_pos = self.pos.copy()
        self.time_in_s = np.zeros((n, len(ACTIVITIES)))
        self.hard_landings = 0
        # Why each robot's latest order was refused ("" once an order starts).
        self.last_refusal = [""] * n
        self._hard: dict[int, bool] = {}  # hops in flight that will land hard
        self.last_delivery_s = 0.0
        self.fuel_limited = team.propellant_limit
        self.log = EventLog()

        # Radio (the link model is made with the random streams, in `reseed`).
        radio = scenario.radio
        self.transport = Transport(self.n_total, radio.buffer_bytes, base=0)
        self._links = None
        self._routes = None
        self._links_dirty = True
        self._los_cache = LosCache()  # line of sight of the pairs that did not move
        self.messages: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        self._msg_received: dict[int, int] = {}
        self._n_delivered_rows = 0

        # Mapping: what has been imaged, and what of it has been delivered to Base 0.
        cam = scenario.camera
        self.rig = SphereXRig(compression_ratio=cam.compression)
        mission = scenario.mission
        self.res_target = mission.resolution_mm2_per_px
        self.coverage = CoverageMap(self.cave, self.rig, cam.criterion,
                                    max_res_mm2_per_px=self.res_target)
        self.delivered_res = np.full(self.coverage.n_faces, np.inf)
        self.rest_points, self.rest_tangents = rest_lattice(self.cave, self.coverage,
                                                            self.robot.radius_m)
        self.target_mask = self.coverage.wall_mask() & mappable_faces(self.cave, self.coverage,
                                                                      self.robot.radius_m)
        self.target_area_m2 = float(self.coverage.area_m2[self.target_mask].sum())
        self.delivered_fraction = 0.0
        self.delivered_area_m2 = 0.0
        # Faces imaged at the target resolution (best_res <= res_target), kept up to date by
        # each capture from the faces it improved, and how often that set changed: readers
        # learn whether anything crossed the resolution without a pass over every face.
        self.imaged = self.coverage.best_res_mm2_per_px <= self.res_target
        self.imaged_updates = 0
        # When each face was first imaged, and first delivered to Base 0, at the target
        # resolution (s, inf never): delivery is stamped at the end of the transport step that
        # completed the face's message (`sim.replay.FaceTimes` reads both).
        self.imaged_t_s = np.full(self.coverage.n_faces, np.inf)
        self.delivered_t_s = np.full(self.coverage.n_faces, np.inf)

        self._rock_closed: list[tuple[int, float]] = []
        # Hop plans by (start, target, propellant): worlds of one cave and robot may share it.
        self.plan_memo: dict[bytes, np.ndarray] = {}
        self._ahead: dict[bytes, np.ndarray] = {}  # hops to plan with the next batch (plan_ahead)
        self.done = False
        self.outcome = ""
        self.reseed(scenario.seed)

    def reseed(self, seed: int) -> None:
        """Derive everything random from `seed`: the independent streams (hops, faults, radio,
        policy), the link model that draws from the radio stream and the fault schedule.
        `World(scenario)` ends with `reseed(scenario.seed)`; a copy of a fresh world reseeded
        is the same as a world built with that seed (the env resets this way)."""
        if seed != self.scenario.seed:
            self.scenario = self.scenario.model_copy(update={"seed": int(seed)})
        seeds = np.random.SeedSequence([0x5157, int(seed)]).spawn(len(_STREAMS))
        self.rng = {k: np.random.default_rng(s) for k, s in zip(_STREAMS, seeds, strict=True)}
        radio = self.scenario.radio
        params = dict(radio.params)
        if radio.model == "disk_los":
            params["range_m"] = radio.range_m
        else:
            params["rng"] = self.rng["radio"]
        self.link_model = make_link_model(radio.model, **params)
        self.faults = draw_faults(self.scenario.faults, self.n, self.rng["faults"])

    # -- views used by policies and the environment ----------------------------------------
    @property
    def free(self) -> np.ndarray:
        """Robots that can take a new action now (not failed, not busy)."""
        return (self.status != FAILED) & (self.busy_until <= self.t + _EPS_S)

    @property
    def node_positions(self) -> np.ndarray:
        return np.vstack([self.cave.base0, self.cave.base1, self.pos])

    def links(self):
        """Radio links among all nodes at the current positions (cached until they change)."""
        if self._links_dirty:
            alive = np.concatenate([[True, True], self.radio_ok & (self.status != FAILED)])
            links = self.link_model(self.node_positions, self.cave, alive=alive,
                                    los_cache=self._los_cache)
            links = self._cut_by_rockfalls(links)
            # Fewest-hop routes depend on the link graph alone (the bases never fail): a move
            # that made or broke no link keeps them.
            if self._routes is None or not same_graph(links, self._links):
                self._routes = routes_to_base(links, base=0, alive=alive)
            self._links = links
            self._links_dirty = False
        return self._links, self._routes

    def deliverable_bytes(self) -> int:
        """Bytes buffered at nodes that have a radio route to Base 0 (the rest are stranded
        until a robot moves)."""
        if self.transport.buffered_bytes == 0:
            return 0
        _, routes = self.links()
        return int(self.transport.buffered()[routes.reachable].sum())

    def heading(self, robots: np.ndarray) -> np.ndarray:
        """Yaw (rad) of robots: along the passage where they stand (panoramas use it)."""
        t = self.tangent(robots)
        return np.arctan2(t[:, 1], t[:, 0])

    def tangent(self, robots: np.ndarray) -> np.ndarray:
        """Unit passage tangent (N,3) at the robots' positions."""
        return self.tangent_at(self.pos[robots])

    def tangent_at(self, points: np.ndarray) -> np.ndarray:
        """Unit passage tangent (N,3) of the passage nearest each point."""
        station, _, passage = self.cave.locate(points)
        out = np.zeros((len(points), 3))
        for k in np.unique(passage):
            sel = passage == k
            p = self.cave.passages[int(k)]
            i = np.clip(np.searchsorted(p.station_m, station[sel]), 0, len(p.station_m) - 1)
            out[sel] = p.tangent[i]
        return out

    def connected(self) -> np.ndarray:
        """Mobile robots with a radio route to Base 0 (N,)."""
        _, routes = self.links()
        return routes.reachable[2:]

    # -- the clock -------------------------------------------------------------------------
    def step(self, actions: Actions | None = None) -> list:
        """Start the actions of free robots, advance to the next decision time, return events."""
        if self.done:
            raise CaveswarmError("the mission is over; build a new World to run another")
        first = len(self.log)
        if actions is not None:
            actions.validate(self.n)
            self._start(actions)
        self._advance(self._next_time())
        return self.log.events[first:]

    def _next_time(self) -> float:
        t = self.t
        limit = self.scenario.mission.time_limit_s
        if self.options.tick_s is not None:
            return min(t + self.options.tick_s, limit)
        busy = self.busy_until[(self.status != FAILED) & (self.busy_until > t + _EPS_S)]
        nxt = float(busy.min()) if busy.size else t + self.options.idle_tick_s
        if self._faults_scheduled():
            nxt = min(nxt, self.faults.next_time(t))
        return min(nxt, limit)

    def _faults_scheduled(self) -> bool:
        """Is any fault scheduled at all? Most missions have none, and then the clock and the
        fault check skip their array work."""
        f = self.faults
        return bool(f.rockfalls) or bool((f.robot_fail_s < math.inf).any()) \
            or bool((f.radio_fail_s < math.inf).any())

    def _advance(self, t_next: float) -> None:
        t0 = self.t
        t_end = self._move_data(t0, t_next)
        dt = t_end - t0
        busy = self.busy_until > t0 + _EPS_S
        activity = _ACTIVITY_BY_STATE[self.status, busy.view(np.int8), self.action + 1]
        self.time_in_s[np.arange(self.n), activity] += dt  # one cell per robot
        self.t = t_end
        if not self.done:
            self._finish_actions(t_end)
            self._apply_faults(t_end)
            if t_end >= self.scenario.mission.time_limit_s - _EPS_S:
                self.done, self.outcome = True, "time_limit"
                self.log.add(t_end, MISSION, "mission", "time_limit",
                             delivered_fraction=self.delivered_fraction)

    # -- starting actions ------------------------------------------------------------------
    def _start(self, actions: Actions) -> None:
        # The free robots' orders grouped by kind, in robot order: usually one robot is free,
        # so a pass in Python beats a numpy mask per kind.
        free = np.flatnonzero(self.free)
        by_kind: dict[int, list[int]] = {}
        for i, k in zip(free.tolist(), actions.kind[free].tolist(), strict=True):
            by_kind.setdefault(k, []).append(i)
        if not by_kind.keys() - {_NONE}:
            return
        stowed = self.status == STOWED
        for i in by_kind.get(_HOLD, ()):
            self._begin(i, Act.HOLD, float(actions.duration_s[i]))
        for i in by_kind.get(_IDLE, ()):
            self._begin(i, Act.IDLE, 0.0)
        def refuse(i: int, a: Act, why: str) -> None:
            self._refuse(i, ACT_NAMES[a], why)

        for i in by_kind.get(_PANORAMA, ()):
            if stowed[i]:
                refuse(i, Act.PANORAMA, "on the surface (descend first)")
            else:
                self._begin(i, Act.PANORAMA, self.rig.panorama_duration_s)

        depth = self.cave.base0[2] - self.cave.base1[2]
        for k, fn, want in ((Act.DESCEND, skylight_descent, True),
                            (Act.ASCEND, skylight_ascent, False)):
            if int(k) not in by_kind:
                continue
            idx = np.array(by_kind[int(k)], np.int64)
            ok_place = stowed[idx] if want else ~stowed[idx] & self._at_foot(idx)
            mode = self.options.descent_mode if want else "burn_coast"
            cost = fn(np.full(idx.size, depth), self.g, fuel_kg=self.usable_fuel(idx),
                      robot=self.robot, mode=mode)
            for j, i in enumerate(idx):
                if not ok_place[j]:
                    refuse(i, k, "not at the top of the shaft" if want else
                           "not at the foot of the shaft")
                elif not cost["feasible"][j]:
                    refuse(i, k, "not enough propellant")
                else:
                    self.fuel_kg[i] -= cost["propellant_kg"][j]
                    self.pending_pos[i] = self._foot_position(i) if want else self.cave.base0
                    self._begin(i, k, float(cost["t_s"][j]),
                                propellant_kg=float(cost["propellant_kg"][j]))

        if _HOP in by_kind or _TRAVEL in by_kind:
            idx = np.array(sorted(by_kind.get(_HOP, []) + by_kind.get(_TRAVEL, [])), np.int64)
            self._start_hops(idx, actions.target[idx], stowed, actions.kind[idx] == _TRAVEL)

    def _start_hops(self, idx: np.ndarray, target: np.ndarray, stowed: np.ndarray,
                    travel: np.ndarray) -> None:
        """Hops and travels (routes of hops), all legs planned in one batched call.

        A travel flies its legs back to back; it stops at the last leg before one that cannot
        be flown (or, with the propellant limit, that the robot cannot afford), and is refused
        only if its first leg cannot. Landing errors of inner legs are taken up by the next
        leg; the last leg's landing error stands.
        """
        on_surface = stowed[idx]
        if on_surface.any():
            for i, tr in zip(idx[on_surface], travel[on_surface], strict=True):
                self._refuse(i, "travel" if tr else "hop", "on the surface (descend first)")
            keep = ~on_surface
            idx, target, travel = idx[keep], target[keep], travel[keep]
        if idx.size == 0:
            return
        if travel.any():
            legs = [route(self.cave, self.pos[i], target[j], self.options.travel_hop_m,
                          self.robot.radius_m) if travel[j] else target[j][None]
                    for j, i in enumerate(idx)]
            n_legs = [len(x) for x in legs]
            owner = np.repeat(np.arange(idx.size), n_legs)  # the robot row of each leg
            ends = np.concatenate(legs)
            starts = np.concatenate([np.vstack([self.pos[i][None], leg[:-1]])
                                     for i, leg in zip(idx, legs, strict=True)])
        else:  # hops only (the usual order): one leg each, from where the robot stands
            n_legs = [1] * idx.size
            owner = np.arange(idx.size)
            ends, starts = target, self.pos[idx]
        first = list(accumulate(n_legs, initial=0))[:-1]  # first leg of each robot row
        fuel = self.usable_fuel(idx)
        plan = self.plan_hops(starts, ends, fuel[owner])
        ok_leg = plan.feasible & ~self._crosses_rockfall(starts, ends)
        spent = np.where(ok_leg, plan.propellant_kg, np.inf)
        flown = []  # (robot row, number of legs flown)
        rows, last = [], []  # the legs flown, and the last leg of each robot that flies
        for j, (lo, n) in enumerate(zip(first, n_legs, strict=True)):
            k = self._legs_flown(ok_leg[lo:lo + n], spent[lo:lo + n], fuel[j])
            if k == 0:
                reason = int(plan.reason[lo])
                why = plan.reason_names()[lo].lower() if reason else \
                    "a rock fall closes the passage"
                if reason == 0 and not ok_leg[lo]:
                    why = "a rock fall closes the passage"
                elif ok_leg[lo]:
                    why = "not_enough_propellant"
                self._refuse(idx[j], "travel" if travel[j] else "hop", why, target=target[j])
            else:
                flown.append((j, k))
                rows.extend(range(lo, lo + k))
                last.append(len(rows) - 1)
        if not flown:
            return
        rows = np.array(rows, np.int64)
        flown_plan = plan if rows.size == len(ends) else _subset_plan(plan, rows)
        out = self.mobility.execute(flown_plan, self.rng["hops"], self.g,
                                    fuel_kg=fuel[owner[rows]], robot=self.robot,
                                    mid_course=self.options.mid_course, config=self.hop_config,
                                    cave=self.cave)
        landing = out.landing[last]  # a copy (fancy index): adjusted below
        planned = ends[rows[last]]
        # A landing off the floor (or not resting on it) settles at the planned point: the
        # mid-course correction and the braking burn absorb the residual miss.
        fz = self.cave.floor_z(landing[:, :2])
        bad = ~np.isfinite(fz) | (out.miss_m[last] > 0.5 * self.cave.spec.width_m)
        landing[bad] = planned[bad]
        landing[~bad, 2] = fz[~bad] + self.robot.radius_m
        # Per-robot totals over its legs (a plain sum of one leg is that leg, so lone hops
        # skip the numpy reductions).
        prop_l, time_l = out.propellant_kg.tolist(), out.t_flight_s.tolist()
        hard_l = out.hard_landing.tolist()
        start = 0
        for m, (j, k) in enumerate(flown):
            sl = slice(start, start + k)
            start += k
            i = int(idx[j])
            if k == 1:
                prop, dur = prop_l[sl.start], time_l[sl.start]
            else:
                prop, dur = float(out.propellant_kg[sl].sum()), float(out.t_flight_s[sl].sum())
            if self.fuel_limited:  # execution errors may ask a few grams more than planned
                prop = min(prop, max(float(self.fuel_kg[i]), 0.0))
            self.fuel_kg[i] -= prop
            self.pending_pos[i] = landing[m]
            kind = Act.TRAVEL if travel[j] else Act.HOP
            extra = {"legs": k, "of_legs": n_legs[j]} if travel[j] else {}
            self._begin(i, kind, dur, propellant_kg=prop, target=target[j],
                        hard=hard_l[start - 1], **extra)

    def _legs_flown(self, ok: np.ndarray, spent: np.ndarray, fuel_kg: float) -> int:
        """How many of a route's legs are flown: the leading legs that can be flown and (with
        the propellant limit) whose running propellant the robot can afford."""
        if ok.size == 1:  # a lone hop: no running sums to take
            return int(bool(ok[0]) and (not self.fuel_limited or spent[0] <= fuel_kg + 1e-12))
        good = np.cumprod(ok).astype(bool)
        if self.fuel_limited:
            good &= np.cumsum(spent) <= fuel_kg + 1e-12
        return int(good.sum())

    def plan_hops(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> HopPlan:
        """Mesh-checked hops (`physics.hop.plan_hops`) in this cave with this robot, memoised
        by (start, target, propellant). The planner is deterministic and plans each row on its
        own, so a hop asked about twice (an env's action mask, then the order itself) is
        planned once with bit-identical results. Only small batches (what a step of a few
        free robots asks) go through the memo; it holds packed rows (`HopPlan.packed`), at most
        _PLAN_MEMO, and is dropped when full. Hops queued by `plan_ahead` are planned in the
        same batch as the first ones the memo lacks."""
        fuel_kg = np.asarray(fuel_kg, np.float64)
        if len(starts) == 0 or len(starts) > _PLAN_MEMO_BATCH:
            return self.mobility.plan(self.cave, starts, ends, fuel_kg=fuel_kg,
                                      robot=self.robot, g=self.g, config=self.hop_config)
        # (K, 7): the memo's keys (concatenate: column_stack's own steps, without its overhead)
        asked = np.concatenate((starts, ends, fuel_kg.reshape(-1, 1)), axis=1)
        keys = [row.tobytes() for row in asked]
        rows = [self.plan_memo.get(k) for k in keys]
        # A hop asked twice in one batch is planned once.
        miss = {k: a for k, a, row in zip(keys, asked, rows, strict=True) if row is None}
        if miss:
            miss.update((k, a) for k, a in self._ahead.items() if k not in self.plan_memo)
            self._ahead.clear()
            todo = np.stack(list(miss.values()))
            a, b, f = (np.ascontiguousarray(todo[:, c]) for c in (slice(0, 3), slice(3, 6), 6))
            new = self.mobility.plan(self.cave, a, b, fuel_kg=f, robot=self.robot, g=self.g,
                                     config=self.hop_config)
            if len(self.plan_memo) + len(miss) > _PLAN_MEMO:
                self.plan_memo.clear()
            # Rows of one small array per batch (at most 2 _PLAN_MEMO_BATCH rows of 160 B).
            for k, row in zip(miss, new.packed(), strict=True):
                self.plan_memo[k] = row
            rows = [self.plan_memo[k] if row is None else row
                    for k, row in zip(keys, rows, strict=True)]
        return HopPlan.unpacked(np.array(rows))  # a fresh (K, 20) array, as np.stack makes

    def plan_ahead(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> None:
        """Queue hops likely to be asked soon (an env's masks at the landing of a robot in
        flight): `plan_hops` plans them with the next hops its memo lacks, in one batch, so
        the planner's fixed cost per call is shared. Only what the memo holds changes, never
        a result. At most _PLAN_MEMO_BATCH hops wait; more are left to be planned when asked."""
        fuel = np.asarray(fuel_kg, np.float64).reshape(-1, 1)
        asked = np.concatenate((starts, ends, fuel), axis=1)  # np.column_stack's own steps
        for a in asked:
            if len(self._ahead) >= _PLAN_MEMO_BATCH:
                break
            k = a.tobytes()
            if k not in self.plan_memo:
                self._ahead[k] = a

    def hops_feasible(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Would a hop of each of `robots` to its row of `targets` be accepted now? The checks
        `step` makes: the planner, the rock falls and (with the limit) the propellant. NaN
        targets are not feasible."""
        robots = np.asarray(robots, np.int64)
        ok = np.isfinite(targets).all(axis=1)
        rows = ok.nonzero()[0]  # ok is 1-D: np.flatnonzero without its ravel
        if rows.size == 0:
            return ok
        asking = robots[rows]
        starts, ends = self.pos[asking], targets[rows]
        fuel = self.usable_fuel(asking)
        plan = self.plan_hops(starts, ends, fuel)
        good = plan.feasible & ~self._crosses_rockfall(starts, ends)
        if self.fuel_limited:
            good &= plan.propellant_kg <= fuel + 1e-12
        ok[rows] = good
        return ok

    def descent_feasible(self, robots: np.ndarray) -> np.ndarray:
        """Could `robots` (on the rim) descend the skylight now? The check `step` makes."""
        robots = np.asarray(robots, np.int64)
        if robots.size == 0:
            return np.zeros(0, bool)
        depth = self.cave.base0[2] - self.cave.base1[2]
        cost = skylight_descent(np.full(robots.size, depth), self.g,
                                fuel_kg=self.usable_fuel(robots), robot=self.robot,
                                mode=self.options.descent_mode)
        return np.asarray(cost["feasible"], bool) & (self.status[robots] == STOWED)

    def _refuse(self, i: int, action: str, why: str, **detail) -> None:
        """An order refused: logged, and kept as the robot's last refusal for the policies."""
        self.last_refusal[i] = why
        self.log.add(self.t, i, action, "refused", reason=why, **detail)

    def usable_fuel(self, idx: np.ndarray) -> np.ndarray:
        """Propellant the physics may spend: what is on board, or (no limit) a full load."""
        if self.fuel_limited:
            return np.maximum(self.fuel_kg[idx], 0.0)
        return np.full(len(idx), self.robot.propellant_kg)

    def _begin(self, i: int, kind: Act, duration_s: float, **detail) -> None:
        self.last_refusal[i] = ""
        self.action[i] = kind
        self.action_start[i] = self.t
        self.busy_until[i] = self.t + duration_s
        if kind != Act.IDLE:
            self.log.add(self.t, i, ACT_NAMES[kind], "started", duration_s=duration_s, **detail)
        if kind in (Act.HOP, Act.TRAVEL):
            self._hard[i] = detail.get("hard", False)

    # -- finishing actions -----------------------------------------------------------------
    def _finish_actions(self, t: float) -> None:
        ending = np.flatnonzero((self.status != FAILED) & (self.busy_until <= t + _EPS_S)
                                & (self.action != _IDLE))
        if ending.size == 0:
            return
        kinds = self.action[ending]
        moved = _MOVES[kinds + 1]
        if moved.any():
            rows = ending[moved]
            self.pos[rows] = self.pending_pos[rows]
            self._links_dirty = True
        ending_l, kinds_l = ending.tolist(), kinds.tolist()
        for i, k in zip(ending_l, kinds_l, strict=True):
            if k == _DESCEND:
                self.status[i] = ACTIVE
            elif k == _ASCEND:
                self.status[i] = STOWED
        pano = ending[kinds == _PANORAMA]
        if pano.size:
            self._capture(pano)
        for i, k in zip(ending_l, kinds_l, strict=True):
            if k in (_HOP, _TRAVEL) and self._hard.pop(i, False):
                self.hard_landings += 1
                self.log.add(t, i, ACT_NAMES[k], "hard_landing")
                if self.rng["faults"].random() < self.faults.hard_landing_failure_prob:
                    self._fail(i, t, "hard landing")
                    continue
            if k != _PANORAMA:
                self.log.add(t, i, ACT_NAMES[k], "done", pos=self.pos[i])
            self.action[i] = _IDLE

    def _capture(self, robots: np.ndarray) -> None:
        """Panoramas that finished: update the imaged map, queue one data message per robot."""
        res = self.coverage.capture(self.pos[robots], self.heading(robots),
                                    t_s=self.action_start[robots], robot_ids=robots)
        improved = res.improved
        now = self.coverage.best_res_mm2_per_px[improved] <= self.res_target
        if (now != self.imaged[improved]).any():
            self.imaged_t_s[improved[now & ~self.imaged[improved]]] = self.t
            self.imaged[improved] = now
            self.imaged_updates += 1
        n_bytes = np.round(res.data_bytes).astype(np.int64)
        ids = self.transport.generate(robots + 2, n_bytes, self.t)
        # The map records which robot gave each improved face its new best value.
        by = self.coverage.robot[res.improved]
        for j, i in enumerate(robots):
            faces = res.improved[by == i]
            vals = self.coverage.best_res_mm2_per_px[faces]
            sel = faces
            if ids[j] >= 0:
                self.messages[int(ids[j])] = (int(n_bytes[j]), faces, vals)
            self.log.add(self.t, i, "panorama", "done", faces_improved=int(sel.size),
                         bytes=int(n_bytes[j]), queued=bool(ids[j] >= 0))

    # -- radio -----------------------------------------------------------------------------
    def _move_data(self, t0: float, t1: float) -> float:
        """Advance the transport over [t0, t1] in short steps; returns where time stopped
        (earlier than t1 if the mission completed on the way)."""
        t = t0
        while t < t1 - _EPS_S:
            dt = min(self.options.transport_step_s, t1 - t)
            if self.transport.buffered_bytes:
                links, routes = self.links()
                before = self.transport.delivered_bytes
                self.transport.step(links, routes, t, dt)
                delivered = self.transport.delivered_bytes > before
                if delivered:
                    self.last_delivery_s = t + dt
                if delivered and self._account_deliveries() and self._mission_complete():
                    self.done, self.outcome = True, "complete"
                    self.log.add(t + dt, MISSION, "mission", "complete",
                                 delivered_fraction=self.delivered_fraction)
                    return t + dt
            t += dt
        return t1

    def _account_deliveries(self) -> bool:
        rows = self.transport.delivered()
        new = slice(self._n_delivered_rows, len(rows["msg_id"]))
        self._n_delivered_rows = len(rows["msg_id"])
        done_any = False
        ids, n_bytes = rows["msg_id"][new].tolist(), rows["bytes"][new].tolist()
        stamps = rows["delivered_s"][new].tolist()
        for mid, nb, t_s in zip(ids, n_bytes, stamps, strict=True):
            self._msg_received[mid] = self._msg_received.get(mid, 0) + nb
            if mid in self.messages and self._msg_received[mid] >= self.messages[mid][0]:
                _, faces, vals = self.messages.pop(mid)
                np.minimum.at(self.delivered_res, faces, vals)
                np.minimum.at(self.delivered_t_s, faces[vals <= self.res_target], t_s)
                done_any = True
        if done_any:
            ok = self.target_mask & (self.delivered_res <= self.res_target)
            self.delivered_area_m2 = float(self.coverage.area_m2[ok].sum())
            self.delivered_fraction = self.delivered_area_m2 / max(self.target_area_m2, 1e-12)
        return done_any

    def _mission_complete(self) -> bool:
        return self.delivered_fraction >= self.scenario.mission.coverage_fraction - 1e-12

    # -- faults ----------------------------------------------------------------------------
    def _apply_faults(self, t: float) -> None:
        if not self._faults_scheduled():
            return
        for i in np.flatnonzero((self.faults.robot_fail_s <= t + _EPS_S) & (self.status != FAILED)):
            self._fail(int(i), t, "random failure")
        lost = (self.faults.radio_fail_s <= t + _EPS_S) & self.radio_ok & (self.status != FAILED)
        for i in np.flatnonzero(lost):
            self.radio_ok[i] = False
            self.transport.fail(np.array([i + 2]))
            self._links_dirty = True
            self.log.add(t, i, "radio", "failed")
        for tf, passage, station in self.faults.rockfalls:
            if tf <= t + _EPS_S and (passage, station) not in self._rock_closed:
                self._rock_closed.append((passage, station))
                self._links_dirty = True
                self.log.add(t, MISSION, "rockfall", "closed", passage=passage, station_m=station)

    def _fail(self, i: int, t: float, why: str) -> None:
        self.status[i] = FAILED
        self.busy_until[i] = t
        self.action[i] = Act.IDLE
        if self.radio_ok[i]:
            self.transport.fail(np.array([i + 2]))
        self._links_dirty = True
        self.log.add(t, i, "robot", "failed", reason=why)

    def _crosses_rockfall(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        out = np.zeros(len(a), bool)
        if not self._rock_closed:
            return out
        sa, _, pa = self.cave.locate(a)
        sb, _, pb = self.cave.locate(b)
        for passage, station in self._rock_closed:
            out |= ((pa == passage) | (pb == passage)) & \
                   ((np.minimum(sa, sb) <= station) & (np.maximum(sa, sb) >= station))
        return out

    def _cut_by_rockfalls(self, links):
        if not self._rock_closed or links.n_links == 0:
            return links
        pos = self.node_positions
        cut = self._crosses_rockfall(pos[links.pairs[:, 0]], pos[links.pairs[:, 1]])
        if not cut.any():
            return links
        keep = ~cut
        return type(links)(links.n_nodes, links.pairs[keep], links.dist_m[keep], links.los[keep],
                           links.quality[keep], links.rate_bps[keep],
                           links.snr_db[keep] if links.snr_db.size else links.snr_db)

    # -- places ----------------------------------------------------------------------------
    def _foot_position(self, i: int) -> np.ndarray:
        """Where robot i lands at the foot of the shaft: spread on a ring around Base 1 so
        robots do not stack."""
        r = 0.5 * min(self.cave.spec.skylight_radius_m, 0.5 * self.cave.spec.width_m)
        a = 2.0 * math.pi * (i % 8) / 8.0
        xy = self.cave.base1[:2] + r * np.array([math.cos(a), math.sin(a)])
        z = self.cave.floor_z(xy[None])[0]
        if not np.isfinite(z):
            return self.cave.base1.copy()
        return np.array([xy[0], xy[1], z + self.robot.radius_m])

    def _at_foot(self, idx: np.ndarray) -> np.ndarray:
        d = np.linalg.norm(self.pos[idx, :2] - self.cave.base1[:2], axis=1)
        return d <= self.cave.spec.skylight_radius_m

    # -- summary ---------------------------------------------------------------------------
    def summary(self) -> dict[str, float]:
        """Headline figures of the mission so far."""
        ledger = self.transport.ledger()
        panoramas = self.log.select(action="panorama", outcome="done")
        return {
            "time_s": self.t,
            "outcome": self.outcome or "running",
            "robots": self.n_total,
            "mobile_robots": self.n,
            "failed": int((self.status == FAILED).sum()),
            "delivered_fraction": self.delivered_fraction,
            "imaged_fraction": float(self.coverage.fraction_mapped(self.res_target,
                                                                   self.target_mask)),
            "fuel_used_kg": float(self.robot.propellant_kg * self.n - self.fuel_kg.sum()),
            "fuel_shortfall_kg": float(np.maximum(-self.fuel_kg, 0.0).sum()),
            "robots_short_of_fuel": int((self.fuel_kg < 0).sum()),
            "max_fuel_used_kg": float((self.robot.propellant_kg - self.fuel_kg).max()),
            "last_delivery_s": self.last_delivery_s,
            # When the mapping was done: the goal reached, or else the last image home.
            "map_time_s": self.t if self.outcome == "complete" else self.last_delivery_s,
            "bytes_generated": int(ledger["generated"]),
            "bytes_delivered": int(ledger["delivered"]),
            "bytes_dropped": int(sum(ledger["dropped"].values())),
            "bytes_buffered": int(ledger["buffered"]),
            "panoramas": len(panoramas),
            "last_image_s": max((e.t_s for e in panoramas), default=0.0),
            "hops": len(self.log.select(action="hop", outcome="started"))
            + sum(e.detail["legs"] for e in self.log.select(action="travel", outcome="started")),
            "hard_landings": self.hard_landings,
        }

    def time_breakdown(self) -> dict[str, float]:
        """Robot-seconds spent in each activity, summed over the team."""
        return {a: float(self.time_in_s[:, k].sum()) for k, a in enumerate(ACTIVITIES)}


def mappable_faces(cave: Cave, coverage: CoverageMap, radius_m: float) -> np.ndarray:
    """Faces the rig could image at the target resolution from some resting place on the floor.

    The mission's coverage goal is a fraction of these: a wall farther than the camera range
    from every resting place, or outside every field of view from them, cannot be imaged at
    that resolution at all (in the paper's 4 m x 3 m tube at 5 mm^2/px the crown of the roof is
    such a wall). Geometry only (`sim.reach`); occlusion is left to the real images.
    """
    reach = coverage.range_m
    pts, tangents = rest_lattice(cave, coverage, radius_m)
    mask = np.zeros(coverage.n_faces, bool)
    mask[faces_seen_from(coverage.rig, reach, pts, tangents, coverage.centroids)] = True
    return mask


def rest_lattice(cave: Cave, coverage: CoverageMap, radius_m: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The resting places considered for panoramas: stations half the camera range apart (at
    most 2 m), five lateral offsets across the floor."""
    step = float(np.clip(coverage.range_m / 2.0, 0.25, 2.0))
    return resting_lattice(cave, radius_m, step, offsets_frac=(-1.0, -0.5, 0.0, 0.5, 1.0))


def _subset_plan(plan, sel: np.ndarray):
    """Rows `sel` of a HopPlan (all its arrays share the first axis)."""
    return replace(plan, **{f.name: getattr(plan, f.name)[sel] for f in fields(plan)})
