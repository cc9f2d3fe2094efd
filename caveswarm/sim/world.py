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
from itertools import accumulate

import numpy as np

from caveswarm.cave import Cave
from caveswarm.config import Scenario
from caveswarm.errors import CaveswarmError
from caveswarm.mapping.camera import SphereXRig
from caveswarm.mapping.coverage import CoverageMap
from caveswarm.physics.body import gravity_mps2
from caveswarm.physics.hop_plan import HopPlan
from caveswarm.physics.mobility import get_mobility
from caveswarm.physics.skylight import skylight_ascent, skylight_descent
from caveswarm.radio.links import LosCache, make_link_model
from caveswarm.radio.network import Transport, routes_to_base, same_graph
from caveswarm.sim.actions import ACT_NAMES, Act, Actions, kind_in
from caveswarm.sim.activity import (
    ACTIVE,
    ACTIVITIES,
    ACTIVITY_BY_STATE,
    FAILED,
    STATUS_NAMES,  # noqa: F401 (imported from here by the env and the CLI)
    STOWED,
)
from caveswarm.sim.build import (
    WorldOptions,
    build_cave,
    build_robot,
    mappable_faces,
    rest_lattice,
    team_size,
)
from caveswarm.sim.events import MISSION, EventLog
from caveswarm.sim.faults import draw_faults
from caveswarm.sim.places import at_foot, foot_position, passage_tangent
from caveswarm.sim.planner import HopPlanner, legs_flown, subset_plan
from caveswarm.sim.rockfalls import crosses_rockfall, cut_links
from caveswarm.sim.routes import order_legs
from caveswarm.sim.summary import mission_summary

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


class World:
    """State of one mission (see the module doc). All arrays are over the N mobile robots."""

    def __init__(self, scenario: Scenario, cave: Cave | None = None,
                 options: WorldOptions | None = None):
        self.scenario = scenario
        self.options = options or WorldOptions()
        self.cave = cave if cave is not None else build_cave(scenario)
        self.g = gravity_mps2(self.cave.spec.body)
        team = scenario.team
        self.robot = build_robot(team)
        self.mobility = get_mobility(team.mobility)  # how hops fly and land
        self.hop_config = self.mobility.hop_config
        self.n_total = team_size(scenario, self.cave)
        self.n = self.n_total - 2
        self.fuel_limited = team.propellant_limit
        cam = scenario.camera
        self.rig = SphereXRig(compression_ratio=cam.compression)
        self.res_target = scenario.mission.resolution_mm2_per_px
        # The map of what has been imaged (its geometry is shared by `fresh` worlds), the
        # resting places for panoramas and the target wall.
        self.coverage = CoverageMap(self.cave, self.rig, cam.criterion,
                                    max_res_mm2_per_px=self.res_target)
        self.rest_points, self.rest_tangents = rest_lattice(self.cave, self.coverage,
                                                            self.robot.radius_m)
        self.target_mask = self.coverage.wall_mask() & mappable_faces(self.cave, self.coverage,
                                                                      self.robot.radius_m)
        self.target_area_m2 = float(self.coverage.area_m2[self.target_mask].sum())
        for shared in (self.rest_points, self.rest_tangents, self.target_mask):
            shared.flags.writeable = False  # shared by `fresh` worlds
        self.planner = HopPlanner(self.mobility, self.cave, self.robot, self.g, self.hop_config)
        self._initial_state()
        self.reseed(scenario.seed)

    # What `fresh` worlds share: set once in `__init__`, never changed by a mission (besides
    # these, a fresh world gets the map's geometry and the planner's memo, not their state).
    _SHARED = ("scenario", "options", "cave", "g", "robot", "mobility", "hop_config", "n_total",
               "n", "fuel_limited", "rig", "res_target", "rest_points", "rest_tangents",
               "target_mask", "target_area_m2")

    def fresh(self, seed: int | None = None) -> World:
        """A World at the start of its mission, seeded `seed` (default: the scenario's): what
        `World(scenario with that seed, cave=self.cave, options)` builds, without rebuilding
        the coverage map's geometry. It shares with this world only `_SHARED`, the map's
        geometry (`CoverageMap.fresh`) and the hop-plan memo (`HopPlanner.sharing_memo`);
        every piece of mission state is built anew by `_initial_state`."""
        new = object.__new__(type(self))
        for k in self._SHARED:
            setattr(new, k, getattr(self, k))
        new.coverage = self.coverage.fresh()
        new.planner = self.planner.sharing_memo()
        new._initial_state()
        new.reseed(self.scenario.seed if seed is None else seed)
        return new

    def _initial_state(self) -> None:
        """Everything a mission changes, as it is at the start (`__init__` and `fresh`)."""
        n = self.n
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
        self.log = EventLog()

        # Radio (the link model is made with the random streams, in `reseed`).
        self.transport = Transport(self.n_total, self.scenario.radio.buffer_bytes, base=0)
        self._links = None
        self._routes = None
        self._links_dirty = True
        self._los_cache = LosCache()  # line of sight of the pairs that did not move
        self.messages: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        self._msg_received: dict[int, int] = {}
        self._n_delivered_rows = 0

        # Mapping: what has been imaged, and what of it has been delivered to Base 0.
        self.delivered_res = np.full(self.coverage.n_faces, np.inf)
        self.delivered_fraction = 0.0
        self.delivered_area_m2 = 0.0
        # Faces imaged at the target resolution (best_res <= res_target), kept up to date by
        # each capture from the faces it improved; it only grows.
        self.imaged = self.coverage.best_res_mm2_per_px <= self.res_target
        # When each face was first imaged, and first delivered to Base 0, at the target
        # resolution (s, inf never): delivery is stamped at the end of the transport step that
        # completed the face's message (`sim.replay.FaceTimes` reads both).
        self.imaged_t_s = np.full(self.coverage.n_faces, np.inf)
        self.delivered_t_s = np.full(self.coverage.n_faces, np.inf)
        self._rock_closed: list[tuple[int, float]] = []
        self.done = False
        self.outcome = ""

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
            if self._rock_closed:
                links = cut_links(links, self.node_positions, self.cave, self._rock_closed)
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
        return passage_tangent(self.cave, points)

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

    def end(self, outcome: str, t_s: float | None = None) -> None:
        """End the mission with `outcome` ("complete", "time_limit", or a driver's own, such
        as run_world's "plan_done"), logged at `t_s` (default: now); `step` refuses after."""
        self.done, self.outcome = True, outcome
        self.log.add(self.t if t_s is None else t_s, MISSION, "mission", outcome,
                     delivered_fraction=self.delivered_fraction)  # fmt: skip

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
        activity = ACTIVITY_BY_STATE[self.status, busy.view(np.int8), self.action + 1]
        self.time_in_s[np.arange(self.n), activity] += dt  # one cell per robot
        self.t = t_end
        if not self.done:
            self._finish_actions(t_end)
            self._apply_faults(t_end)
            if t_end >= self.scenario.mission.time_limit_s - _EPS_S:
                self.end("time_limit")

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
            ok_place = stowed[idx] if want else ~stowed[idx] & at_foot(self.cave, self.pos[idx])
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
                    self.pending_pos[i] = foot_position(self.cave, self.robot.radius_m, i) \
                        if want else self.cave.base0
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
        starts, ends, owner, n_legs = order_legs(self.cave, self.pos[idx], target, travel,
                                                 self.options.travel_hop_m, self.robot.radius_m)
        first = list(accumulate(n_legs, initial=0))[:-1]  # first leg of each robot row
        fuel = self.usable_fuel(idx)
        plan = self.plan_hops(starts, ends, fuel[owner])
        ok_leg = plan.feasible & ~crosses_rockfall(self.cave, self._rock_closed, starts, ends)
        spent = np.where(ok_leg, plan.propellant_kg, np.inf)
        flown = []  # (robot row, number of legs flown)
        rows, last = [], []  # the legs flown, and the last leg of each robot that flies
        for j, (lo, n) in enumerate(zip(first, n_legs, strict=True)):
            k = legs_flown(ok_leg[lo:lo + n], spent[lo:lo + n], fuel[j], self.fuel_limited)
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
        flown_plan = plan if rows.size == len(ends) else subset_plan(plan, rows)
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

    def plan_hops(self, starts: np.ndarray, ends: np.ndarray, fuel_kg: np.ndarray) -> HopPlan:
        """Mesh-checked hops in this cave with this robot (`HopPlanner.plan`: memoised)."""
        return self.planner.plan(starts, ends, fuel_kg)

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
        good = plan.feasible & ~crosses_rockfall(self.cave, self._rock_closed, starts, ends)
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
        n_bytes = np.round(res.data_bytes).astype(np.int64)
        ids = self.transport.generate(robots + 2, n_bytes, self.t)
        # The map records which robot gave each improved face its new best value.
        by = self.coverage.robot[res.improved]
        for j, i in enumerate(robots):
            faces = res.improved[by == i]
            vals = self.coverage.best_res_mm2_per_px[faces]
            if ids[j] >= 0:
                self.messages[int(ids[j])] = (int(n_bytes[j]), faces, vals)
            self.log.add(self.t, i, "panorama", "done", faces_improved=int(faces.size),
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
                    self.end("complete", t + dt)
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

    # -- summary ---------------------------------------------------------------------------
    def summary(self) -> dict[str, float]:
        """Headline figures of the mission so far (`sim.summary.mission_summary`)."""
        return mission_summary(self)

    def time_breakdown(self) -> dict[str, float]:
        """Robot-seconds spent in each activity, summed over the team."""
        return {a: float(self.time_in_s[:, k].sum()) for k, a in enumerate(ACTIVITIES)}
