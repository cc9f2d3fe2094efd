"""The fuel-aware team: every robot maps the cave around its own relay slot with the propellant
it can spare, then holds that slot; spare robots share the work and take over failed relays.

Why not the paper's operation: there one explorer images the whole cave while the others only
relay, so the explorer's 0.5 kg runs out within a few hundred metres while the relays keep most
of theirs. Here the chain of `radio.relays.plan_relays` is the plan of roles: robot k holds
slot k, and the target walls nearest slot k are its cell. Every robot flies out to its cell
(long hops, cheap per metre), images it stop by stop (`StopPlanner`) and ends at its slot, so
the whole team's propellant goes into imaging and the cells are imaged in parallel. Robots
beyond the chain's needs (spares) join the cells whose work per kilogram a robot can still
spend there is largest, and split them by equal work per kilogram.

Fuel is planned, not hoped for (`policies.fuel.FuelModel`, a closed-form estimate times a
safety factor): before each stop a robot checks that it can fly there and then home to its
slot; when it cannot, it hands the rest of its cell to a pool and goes home. A robot whose own
work is done and which still has propellant takes pooled work it can afford, the one with most
propellant first. So robots never run dry away from their slot, where a gap would cut the radio
path of everyone farther out.

Where robots can fail (the scenario schedules faults), the robots beyond the chain do not
map: they wait stowed on the rim with full tanks (`reserves="auto"`, or give a number). When
a relay fails (or cannot reach its slot), the spare with the most propellant that can reach
the empty slot takes it, reserves first; with no spare, the relay at the far end of that
passage closes the gap (the far end is then out of reach, but the chain behind it holds).
Robots out of the chain stay where they stopped and relay from there.
"""

from __future__ import annotations

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.policies.chain import ARRIVE_M, chain_slots, toward
from caveswarm.policies.fuel import FuelModel
from caveswarm.policies.moves import StopPlanner, sweep_key
from caveswarm.sim.actions import Act, Actions, kind_in
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

MAX_HOP_M = 30.0
# Estimated propellant is multiplied by this before a robot commits to a move (execution
# errors, mid-course corrections, lateral steps and grade are not in the estimate) ...
SAFETY = 1.3
# ... and this much (kg) always stays in the tanks on top.
MARGIN_KG = 0.01
# A robot that has moved this often toward one goal without reaching it gives that goal up.
MAX_MOVES_PER_GOAL = 8
# A panorama stop need not be exact (m); a robot this close to its slot relays from there.
AT_STOP_M = 0.3
NEAR_SLOT_M = 1.0

MAPPING, RETURNING, HOLDING, STRANDED = 0, 1, 2, 3
STATE_NAMES = ("mapping", "returning", "holding", "stranded")


class FuelAwareTeam:
    name = "fuel_aware"

    def __init__(
        self, max_hop_m: float = MAX_HOP_M, safety: float = SAFETY, reserves: int | str = "auto"
    ):
        if not 0.5 <= max_hop_m <= 200.0:
            raise ConfigError(
                "mission.policy_params.max_hop_m", max_hop_m, "must be in [0.5, 200] m"
            )
        if not 1.0 <= safety <= 5.0:
            raise ConfigError("mission.policy_params.safety", safety, "must be in [1, 5]")
        if reserves != "auto" and not (isinstance(reserves, int) and reserves >= 0):
            raise ConfigError(
                "mission.policy_params.reserves", reserves, 'must be "auto" or a whole number >= 0'
            )
        self.reserves = reserves
        self.max_hop_m = float(max_hop_m)
        self.safety = float(safety)
        self.finished = False

    # -- planning --------------------------------------------------------------------------
    def reset(self, world: World) -> None:
        self.fuel = FuelModel(world, leg_m=world.options.travel_hop_m)
        self.chain = chain_slots(world)
        n, k_slots = world.n, len(self.chain)
        held = min(n, k_slots)
        self.home = np.full(n, -1, np.int64)  # slot of each robot (-1: none)
        self.home[:held] = np.arange(held)
        self.holder = np.full(k_slots, -1, np.int64)  # robot of each slot (-1: none)
        self.holder[:held] = np.arange(held)
        self.abandoned = np.zeros(k_slots, bool)  # slots nobody can hold any more
        self.abandoned[held:] = True
        self.state = np.full(n, MAPPING, np.int64)
        spare = n - held
        if self.reserves == "auto":
            n_reserve = spare if _faults_scheduled(world.scenario.faults) else 0
        else:
            n_reserve = min(int(self.reserves), spare)
        self.reserve = np.zeros(n, bool)  # waiting stowed on the rim until a slot needs them
        self.reserve[n - n_reserve :] = n_reserve > 0
        self.state[self.reserve] = HOLDING
        self.plan: list[StopPlanner | None] = self._cells(world, held, n - n_reserve)
        self.pool: list[StopPlanner] = []
        self.pool_version = 0  # bumped when work enters the pool
        self.pool_seen = np.full(n, -1, np.int64)  # the version each robot last looked at
        self.stop: list[tuple[int, np.ndarray] | None] = [None] * n
        self.hop_cap = np.full(n, self.max_hop_m)
        self.moves = np.zeros(n, np.int64)
        self.last_order = np.full(n, Act.NONE, np.int64)
        self.last_pos = world.pos.copy()
        self.finished = False

    def _spendable(self, world: World, slot_points: np.ndarray) -> np.ndarray:
        """Propellant (kg) a robot could spend on imaging in each cell: a full load less the
        descent and the trip from the foot of the shaft to the cell's slot, with the safety
        factor and margin (never below a gram, so every cell can be weighed)."""
        full = world.robot.propellant_kg
        foot = np.repeat(world.cave.base1[None], len(slot_points), axis=0)
        trip = self.fuel.route_kg(self.fuel.path_m(foot, slot_points), full)
        return np.maximum(full - 0.05 * full - self.safety * trip - MARGIN_KG, 1e-3)

    def _cells(self, world: World, held: int, n: int) -> list[StopPlanner | None]:
        """The share of the target walls of each of the first n robots (see the module
        doc); none for the others (reserves)."""
        faces = np.flatnonzero(world.target_mask)
        plans: list[StopPlanner | None] = [None] * world.n
        if faces.size == 0:
            return plans
        cov = world.coverage
        if held == 0:  # no chain needed (the cave is in Base 1's reach): one cell for all
            cell = np.zeros(faces.size, np.int64)
            points = world.cave.base1[None]
            workers: list[list[int]] = [[]]
            spares = list(range(n))
        else:
            cell = self._nearest_slot(world, faces, held)
            points = self.chain.point[:held]
            workers = [[k] for k in range(held)]
            spares = list(range(held, n))
        area = np.bincount(cell, weights=cov.area_m2[faces], minlength=len(points))
        spend = self._spendable(world, points)
        budget = spend * np.array([len(w) for w in workers], float)
        for r in spares:  # each to the cell with the most work per kilogram it can spend
            k = int(np.argmax(area / np.maximum(budget, 1e-9)))
            workers[k].append(r)
            budget[k] += spend[k]
        key = sweep_key(world)[faces]
        for k, robots in enumerate(workers):
            mine = np.flatnonzero(cell == k)
            if mine.size == 0 or not robots:
                continue
            mine = mine[np.argsort(key[mine], kind="stable")]
            # Equal shares of the cell's area by sweep order (its robots are alike).
            cum = np.cumsum(cov.area_m2[faces[mine]])
            edges = np.searchsorted(cum, cum[-1] * np.arange(1, len(robots)) / len(robots))
            for r, part in zip(robots, np.split(mine, edges), strict=True):
                if part.size:
                    plans[r] = StopPlanner(world, self._mask(world, faces[part]))
        return plans

    def _nearest_slot(self, world: World, faces: np.ndarray, held: int) -> np.ndarray:
        """Index of the held slot nearest each face: by station on the face's own passage,
        else (a passage without a slot of its own) by distance."""
        station, _, passage = world.cave.locate(world.coverage.centroids[faces])
        sp, ss = self.chain.passage[:held], self.chain.station_m[:held]
        out = np.empty(faces.size, np.int64)
        for p in np.unique(passage):
            sel = passage == p
            own = np.flatnonzero(sp == p)
            if own.size:
                d = np.abs(station[sel][:, None] - ss[own][None, :])
                out[sel] = own[np.argmin(d, axis=1)]
            else:
                c = world.coverage.centroids[faces[sel]]
                d = np.linalg.norm(c[:, None, :] - self.chain.point[:held][None], axis=2)
                out[sel] = np.argmin(d, axis=1)
        return out

    @staticmethod
    def _mask(world: World, faces: np.ndarray) -> np.ndarray:
        mask = np.zeros(world.coverage.n_faces, bool)
        mask[faces] = True
        return mask

    # -- estimates -------------------------------------------------------------------------
    def _home_point(self, i: int, fallback: np.ndarray) -> np.ndarray:
        k = int(self.home[i])
        return self.chain.point[k] if k >= 0 else fallback

    def _affords(self, world: World, i: int, *legs: tuple[np.ndarray, np.ndarray]) -> bool:
        """Can robot i fly these legs in turn, with the safety factor and margin?"""
        fuel = float(world.fuel_kg[i]) if world.fuel_limited else world.robot.propellant_kg
        need = sum(self.fuel.trip_kg(a, b, fuel) for a, b in legs)
        return self.safety * need + MARGIN_KG <= fuel

    # -- roles -----------------------------------------------------------------------------
    def _give_back(self, world: World, i: int) -> None:
        """Robot i's open work goes to the pool."""
        plan, self.plan[i], self.stop[i] = self.plan[i], None, None
        if plan is None:
            return
        rest = plan.hand_over()
        if rest.size:
            self.pool.append(StopPlanner(world, self._mask(world, rest)))
            self.pool_version += 1

    def _take_pool(self, world: World, i: int) -> StopPlanner | None:
        """The pooled work nearest robot i that it can afford (there and home again)."""
        best, best_d = None, np.inf
        for plan in list(self.pool):
            nxt = plan.next_stop()
            if nxt is None:
                self.pool.remove(plan)
                continue
            point = nxt[1]
            d = float(self.fuel.path_m(world.pos[i][None], point[None])[0])
            home = self._home_point(i, point)
            if d < best_d and self._affords(world, i, (world.pos[i], point), (point, home)):
                best, best_d = plan, d
        if best is not None:
            self.pool.remove(best)
        return best

    def _keep_chain(self, world: World) -> None:
        """Refill slots whose robot failed or cannot get there (see the module doc)."""
        alive = world.status != FAILED
        for i in np.flatnonzero(~alive):
            self._give_back(world, int(i))
        for k in range(len(self.chain)):
            h = int(self.holder[k])
            if h >= 0 and (not alive[h] or self.state[h] == STRANDED):
                self.holder[k] = -1
                self.home[h] = -1
            if self.holder[k] >= 0 or self.abandoned[k]:
                continue
            r = self._replacement(world, k, alive)
            if r < 0:
                self.abandoned[k] = True
                continue
            self.holder[k], self.home[r] = r, k
            self._give_back(world, r)
            self.state[r] = RETURNING
            self.moves[r] = 0

    def _replacement(self, world: World, k: int, alive: np.ndarray) -> int:
        """A robot to hold slot k: the spare with the most propellant that can get there, else
        the holder of the far end of k's passage (a slot no other slot hears through)."""
        point = self.chain.point[k]
        ok = (
            alive
            & (self.home < 0)
            & (self.state != STRANDED)
            & ((world.status == ACTIVE) | self.reserve)
        )
        order = np.lexsort((-world.fuel_kg[ok], ~self.reserve[ok]))  # reserves, then most fuel
        for r in np.flatnonzero(ok)[order]:
            start = world.cave.base1 if world.status[r] == STOWED else world.pos[r]
            if self._affords(world, int(r), (start, point)):
                self.reserve[r] = False
                return int(r)
        same = (
            (self.chain.passage == self.chain.passage[k])
            & (self.chain.station_m > self.chain.station_m[k])
            & (self.holder >= 0)
        )
        heard = set(self.chain.parent[self.holder >= 0].tolist())
        for j in np.flatnonzero(same)[::-1]:
            r = int(self.holder[j])
            if j in heard or not alive[r] or world.status[r] != ACTIVE:
                continue
            if self._affords(world, r, (world.pos[r], point)):
                self.holder[j] = -1
                self.abandoned[j] = True
                self.home[r] = -1
                return r
        return -1

    # -- decisions -------------------------------------------------------------------------
    def act(self, world: World) -> Actions:
        actions = Actions.none(world.n)
        free = world.free
        moved = np.linalg.norm(world.pos - self.last_pos, axis=1) >= 1e-9
        moving = free & kind_in(self.last_order, Act.HOP, Act.TRAVEL)
        refused = moving & ~moved
        self.hop_cap[refused] = np.maximum(self.hop_cap[refused] / 2.0, 1.0)
        self.hop_cap[moving & moved] = self.max_hop_m
        self._keep_chain(world)
        actions.set(np.flatnonzero(free & (world.status == STOWED) & ~self.reserve), Act.DESCEND)
        for i in np.flatnonzero(free & (world.status == ACTIVE)).tolist():
            if world.last_refusal[i] == "not_enough_propellant" and self.state[i] != HOLDING:
                self._give_back(world, i)
                self.state[i] = STRANDED if not self._near_home(world, i) else HOLDING
            if self.state[i] == HOLDING and self.pool and self.pool_seen[i] < self.pool_version:
                self.pool_seen[i] = self.pool_version
                self._resume(world, i)
            if self.state[i] == MAPPING:
                self._map(world, actions, i, bool(refused[i]))
            if self.state[i] == RETURNING:
                self._go_home(world, actions, i, bool(refused[i]))
            if self.state[i] in (HOLDING, STRANDED) and actions.kind[i] == Act.NONE:
                actions.set(i, Act.IDLE)
        settled = (self.state == HOLDING) | (self.state == STRANDED) | (world.status == FAILED)
        waiting = self.reserve & (world.status == STOWED)
        self.finished = bool(
            settled.all()
            and (free | (world.status == FAILED)).all()
            and ((world.status != STOWED) | waiting).all()
        )
        self.last_order = np.where(free, actions.kind, self.last_order)
        self.moves += free & kind_in(actions.kind, Act.HOP, Act.TRAVEL)
        self.last_pos = world.pos.copy()
        return actions

    def _near_home(self, world: World, i: int) -> bool:
        k = int(self.home[i])
        return k < 0 or np.linalg.norm(world.pos[i] - self.chain.point[k]) <= NEAR_SLOT_M

    def _resume(self, world: World, i: int) -> None:
        """A robot holding its slot with propellant left takes pooled work it can afford."""
        plan = self._take_pool(world, i)
        if plan is not None:
            self.plan[i], self.stop[i] = plan, None
            self.state[i] = MAPPING
            self.moves[i] = 0
            self.last_order[i] = Act.NONE

    def _map(self, world: World, actions: Actions, i: int, refused: bool) -> None:
        stuck = (refused and self.hop_cap[i] <= 1.0) or self.moves[i] > MAX_MOVES_PER_GOAL
        plan = self.plan[i]
        if self.last_order[i] == Act.PANORAMA or stuck:
            if plan is not None and self.last_order[i] == Act.PANORAMA:
                plan.mark_done(world.pos[i])
            elif plan is not None:  # no way to get there: never that stop again
                plan.give_up_stop()
            self.stop[i] = None
            self.hop_cap[i] = self.max_hop_m
            self.moves[i] = 0
        while self.stop[i] is None:
            nxt = plan.next_stop() if plan is not None else None
            if nxt is not None:
                self.stop[i] = nxt
                break
            plan = self.plan[i] = self._take_pool(world, i)
            if plan is None:
                self.state[i] = RETURNING
                self.moves[i] = 0
                return
        passage, point = self.stop[i]
        pos = world.pos[i]
        if not self._affords(world, i, (pos, point), (point, self._home_point(i, point))):
            self._give_back(world, i)  # others with more propellant may get there
            self.state[i] = RETURNING
            self.moves[i] = 0
            return
        if np.linalg.norm(pos - point) < AT_STOP_M:
            actions.set(i, Act.PANORAMA)
            return
        self._move(world, actions, i, passage, point, refused)

    def _go_home(self, world: World, actions: Actions, i: int, refused: bool) -> None:
        k = int(self.home[i])
        if k < 0:  # out of the chain: relay from where it stopped
            self.state[i] = HOLDING
            return
        point = self.chain.point[k]
        near = np.linalg.norm(world.pos[i] - point)
        give_up = self.moves[i] > MAX_MOVES_PER_GOAL or (refused and self.hop_cap[i] <= 1.0)
        if near < ARRIVE_M or give_up:
            self.state[i] = HOLDING if near <= NEAR_SLOT_M else STRANDED
            self.moves[i] = 0
            return
        self._move(world, actions, i, int(self.chain.passage[k]), point, refused)

    def _move(
        self, world: World, actions: Actions, i: int, passage: int, point: np.ndarray, refused: bool
    ) -> None:
        """One macro-action toward `point`: a travel when it is far, else a hop."""
        if np.linalg.norm(world.pos[i] - point) > self.hop_cap[i] and not refused:
            actions.set(i, Act.TRAVEL, point)
            return
        station = float(world.cave.locate(point[None])[0][0])
        target = toward(world, i, passage, station, point, float(self.hop_cap[i]))
        if target is None:
            actions.set(i, Act.PANORAMA if self.state[i] == MAPPING else Act.IDLE)
        else:
            actions.set(i, Act.HOP, target)


def _faults_scheduled(faults) -> bool:
    """Does the scenario let robots fail (random failures, hard-landing damage, losses)?"""
    return (
        np.isfinite(faults.robot_mtbf_s)
        or faults.hard_landing_failure_prob > 0.0
        or bool(faults.losses)
    )
