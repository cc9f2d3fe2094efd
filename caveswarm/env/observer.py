"""`Observer`: the World read as the env's observations, masks and orders (the tables of
caveswarm.env.spaces say what each component and action means).

What it keeps between World steps, so that a step costs what changed and not a pass over the
team or the map: the robots' stations (re-located only for robots that moved), the imaged wall
per (passage, station) bin (re-read only when a face crossed the resolution), the observation
columns that only change then, each robot's hop targets, and where robots in flight will land
(their masks' hops are queued with the World's planner, `HopPlanner.plan_ahead`, and planned
in one batch). Every shortcut gives the numbers of the plain computation, bit for bit
(tests/env/test_observer_caches.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from caveswarm.cave.passage import along_passage, along_stations, passage_groups
from caveswarm.env.spaces import (
    BIN_M,
    BUSY_SCALE_S,
    DESCEND,
    FRONTIER_DONE_FRAC,
    FRONTIER_SCALE_M,
    HOLD,
    HOP_DELTA_M,
    HOPS_SCALE,
    LINKS_SCALE,
    N_ACTIONS,
    OBS_DIM,
    OBS_HIGH,
    OBS_LOW,
    PANORAMA,
    WINDOW_M,
)
from caveswarm.sim.actions import Act, Actions, kind_in
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

# The World order each discrete action gives (its hops: 1..7).
_ORDER_KIND = np.array([Act.HOLD] + [Act.HOP] * 7 + [Act.PANORAMA, Act.DESCEND], np.int64)

# Station offsets (m) of the edges of the coverage windows: behind, the robot, ahead (as a
# column, to broadcast over robots; + 0.0 leaves every station's bin as it is).
_WINDOW_EDGES_M = np.array([[-WINDOW_M], [0.0], [WINDOW_M]])


@dataclass
class CaveBins:
    """Target wall binned by (passage, station) once per world: `BIN_M` bins, so that coverage
    ahead/behind and the frontier are window sums over arrays rather than face loops."""

    offset: np.ndarray  # (P,) first bin of each passage
    n_bins: np.ndarray  # (P,)
    length_m: np.ndarray  # (P,) passage length
    face_bin: np.ndarray  # (F_target,) global bin of each target face
    target_faces: np.ndarray  # (F_target,) face indices
    target_area: np.ndarray  # (B,) m^2 of target wall per bin
    face_area: np.ndarray  # (F_target,) m^2 of each target face (geometry: read once)

    @classmethod
    def build(cls, world: World) -> CaveBins:
        cave = world.cave
        faces = np.flatnonzero(world.target_mask)
        station, _, passage = cave.locate(world.coverage.centroids[faces])
        length = np.array([p.station_m[-1] for p in cave.passages], np.float64)
        n_bins = (np.ceil(length / BIN_M) + 1).astype(np.int64)
        offset = np.concatenate([[0], np.cumsum(n_bins)[:-1]])
        b = np.clip(np.floor(station / BIN_M).astype(np.int64), 0, n_bins[passage] - 1)
        face_bin = offset[passage] + b
        face_area = world.coverage.area_m2[faces]
        area = np.bincount(face_bin, face_area, minlength=int(n_bins.sum()))
        return cls(offset, n_bins, length, face_bin, faces, area, face_area)


def _targets_key(station: np.ndarray, passage: np.ndarray, frontier: np.ndarray, i: int) -> bytes:
    """What row i's hop targets follow from (its station, passage and frontier), as exact
    bytes: the key under which the observer keeps a robot's targets."""
    return (station[i : i + 1].tobytes() + passage[i : i + 1].tobytes()
            + frontier[i : i + 1].tobytes())  # fmt: skip


class Observer:
    """Computes observations, the centralised state, masks and the decoded World orders."""

    def __init__(
        self,
        world: World,
        hold_s: float = 10.0,
        max_hop_m: float = 25.0,
        exact_masks: bool = True,
        bins: CaveBins | None = None,
    ):
        self.bins = bins if bins is not None else CaveBins.build(world)
        self.hold_s = hold_s
        self.max_hop_m = max_hop_m
        self.exact_masks = exact_masks
        self.cum_target = np.concatenate([[0.0], np.cumsum(self.bins.target_area)])
        self._n_imaged: int | None = None  # faces at the target resolution when the map was read
        self._pos: np.ndarray | None = None  # robot positions last read
        self._open_centres: dict[int, np.ndarray] = {}  # per passage, until the map changes
        # observe's columns that only change with a refresh or a failure (_settled_columns)
        self._settled: np.ndarray | None = None
        self._settled_alive: bytes | None = None
        # robot -> (key, (7, 3) hop targets): the last targets of each robot (see hop_targets)
        self._hop_memo: dict[int, tuple[bytes, np.ndarray]] = {}
        # robot -> (landing bytes, its station, offset, passage): the landing last queued
        # (_plan_ahead), located then, so that `_locate` need not locate it again on arrival
        self._ahead_at: dict[int, tuple[bytes, float, float, int]] = {}
        self.refresh(world)

    # -- per-step world summaries ----------------------------------------------------------
    def refresh(self, world: World) -> None:
        """Re-read what changed: imaged wall per bin (after a map update), the stations of the
        robots that moved, and frontiers (all after a map update, else those that moved).
        `observe`, `hop_targets` and `masks` read the world as of the last refresh."""
        # The imaged set only grows (a face's best resolution only improves), so it changed
        # exactly when its size did: one count over the faces, no copy of the set.
        n_imaged = int(np.count_nonzero(world.imaged))
        map_changed = n_imaged != self._n_imaged
        if map_changed:
            self._read_map(world)
            self._n_imaged = n_imaged
        moved = self._moved(world.pos)
        if moved.size:
            self._locate(world, moved)
        if map_changed:
            self._frontier = self._nearest_open(self.station, self.passage)
        elif moved.size:
            frontier = self._frontier.copy()
            frontier[moved] = self._nearest_open(self.station[moved], self.passage[moved])
            self._frontier = frontier
        if map_changed or moved.size:
            self._settled = None

    def _read_map(self, world: World) -> None:
        """Imaged wall per bin and the open bins, after a face crossed the resolution (the
        World keeps `imaged` and counts its changes; most map updates change nothing: a team
        images much wall again, or not well enough)."""
        b = self.bins
        ok = world.imaged[b.target_faces]
        self.imaged_bin = np.bincount(b.face_bin[ok], b.face_area[ok],
                                      minlength=b.target_area.size)  # fmt: skip
        self.imaged_area_m2 = float(self.imaged_bin.sum())
        self.cum_imaged = np.concatenate([[0.0], np.cumsum(self.imaged_bin)])
        self.open_bin = (b.target_area > 0) & (self.imaged_bin < FRONTIER_DONE_FRAC * b.target_area)
        self._open_centres = {}

    def _moved(self, pos: np.ndarray) -> np.ndarray:
        """Rows of `pos` whose bytes differ from the positions last read (all of them at
        first): bytes, so that what is kept is what locating every robot afresh would give."""
        if self._pos is None:
            return np.arange(len(pos))
        if pos.tobytes() == self._pos.tobytes():  # the cheap test first: often none moved
            return np.zeros(0, np.int64)
        bits = np.ascontiguousarray(pos).view(np.int64)
        return np.flatnonzero((bits != self._pos.view(np.int64)).any(axis=1))

    def _locate(self, world: World, rows: np.ndarray) -> None:
        """Station, offset and passage of `rows` (cave.locate works row by row, so locating
        only the robots that moved gives the same arrays; a robot that landed where
        `_plan_ahead` located its landing takes that answer). New arrays, not written in place:
        callers may hold the old ones."""
        pos = world.pos
        if self._pos is None:
            self._pos = pos.copy()
            self.station, self.offset, self.passage = world.cave.locate(pos[rows])
            return
        self._pos[rows] = pos[rows]
        self.station = self.station.copy()
        self.offset = self.offset.copy()
        self.passage = self.passage.copy()
        todo = []
        for i in rows.tolist():
            known = self._ahead_at.get(i)
            if known is not None and known[0] == pos[i].tobytes():
                self.station[i], self.offset[i], self.passage[i] = known[1:]
            else:
                todo.append(i)
        if todo:
            self.station[todo], self.offset[todo], self.passage[todo] = \
                world.cave.locate(pos[todo])  # fmt: skip

    def _windows(self) -> np.ndarray:
        """(2, N): the imaged fraction of the target wall within `WINDOW_M` behind (row 0)
        and ahead of (row 1) each robot, both windows in one pass over their three edges."""
        b = self.bins
        p = self.passage
        edge_m = self.station + _WINDOW_EDGES_M  # (3, N): behind, here, ahead
        i = b.offset[p] + np.clip(np.floor(edge_m / BIN_M).astype(np.int64), 0, b.n_bins[p])
        cum_t, cum_i = self.cum_target[i], self.cum_imaged[i]
        tgt = cum_t[1:] - cum_t[:-1]
        img = cum_i[1:] - cum_i[:-1]
        return np.where(tgt > 0, img / np.maximum(tgt, 1e-12), 1.0)

    def _centres(self, k: int) -> np.ndarray:
        """Station (m) of the centre of every open bin of passage `k` (kept until the map
        changes: at most one array per passage)."""
        centre = self._open_centres.get(k)
        if centre is None:
            b = self.bins
            open_b = np.flatnonzero(self.open_bin[b.offset[k] : b.offset[k] + b.n_bins[k]])
            centre = self._open_centres[k] = (open_b + 0.5) * BIN_M
        return centre

    def _nearest_open(self, station: np.ndarray, passage: np.ndarray) -> np.ndarray:
        """Station (m) of the nearest open bin on each passage at each station (NaN: none);
        row by row, so any subset of the robots can be brought up to date alone."""
        out = np.full(station.shape, np.nan)
        for k, sel in passage_groups(passage):  # passages, not robots or faces
            centre = self._centres(k)
            if centre.size == 0:
                continue
            s = station[sel]
            j = np.minimum(np.searchsorted(centre, s), centre.size - 1)  # = clip to 0..size-1
            jm = np.maximum(j - 1, 0)
            c1, c0 = centre[j], centre[jm]
            out[sel] = np.where(np.abs(c1 - s) < np.abs(c0 - s), c1, c0)
        return out

    # -- observations ----------------------------------------------------------------------
    def observe(self, world: World) -> np.ndarray:
        """(N, OBS_DIM) float32, row i for robot i (see the module table)."""
        alive = world.status != FAILED
        o = self._settled_columns(world, alive).copy()
        depth = max(float(world.cave.base0[2] - world.cave.base1[2]), 1e-9)
        o[:, 2] = (world.pos[:, 2] - world.cave.base1[2]) / depth
        o[:, 3] = world.status == STOWED
        o[:, 4] = alive
        o[:, 5] = world.fuel_kg / max(world.robot.propellant_kg, 1e-12)
        o[:, 6] = np.maximum(world.busy_until - world.t, 0.0) / BUSY_SCALE_S
        links, routes = world.links()
        hops = routes.hops[2:]
        routed = hops >= 0
        o[:, 7] = routed
        o[:, 8] = np.where(routed, hops / HOPS_SCALE, 1.0)
        if links.n_links:
            pairs = links.pairs.ravel()
            count = np.bincount(pairs, minlength=world.n_total)  # (int / float: as float64)
            best = np.zeros(world.n_total)
            np.maximum.at(best, pairs, np.repeat(links.quality, 2))
            o[:, 9] = count[2:] / LINKS_SCALE
            o[:, 10] = best[2:]
        o[:, 11] = world.transport.buffered()[2:] / max(
            float(world.scenario.radio.buffer_bytes), 1.0
        )
        o[:, 18] = world.delivered_fraction
        o[:, 19] = world.t / world.scenario.mission.time_limit_s
        o[~alive] = 0.0
        return into_box(o).astype(np.float32)

    def _settled_columns(self, world: World, alive: np.ndarray) -> np.ndarray:
        """(N, OBS_DIM) with the columns that change only with a refresh (stations, coverage,
        frontiers, teammates) or a failure filled in, the rest zero; rebuilt only then."""
        alive_key = alive.tobytes()
        if self._settled is not None and alive_key == self._settled_alive:
            return self._settled
        spec = world.cave.spec
        b = self.bins
        o = np.zeros((world.n, OBS_DIM), np.float64)
        o[:, 0] = self.station / np.maximum(b.length_m[self.passage], 1e-9)
        o[:, 1] = self.offset / (0.5 * spec.width_m)
        o[:, 13], o[:, 12] = self._windows()
        has = np.isfinite(self._frontier)
        o[:, 14] = np.where(has, self._frontier - self.station, 0.0)
        o[:, 14] /= FRONTIER_SCALE_M
        o[:, 15] = has
        ahead, behind = self._mates(world, alive)
        rng_m = world.scenario.radio.range_m
        o[:, 16] = ahead / rng_m
        o[:, 17] = behind / rng_m
        self._settled, self._settled_alive = o, alive_key
        return o

    def _mates(self, world: World, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) to the nearest alive teammate ahead and behind on the same passage
        (bases count as behind); 2 radio ranges when there is none."""
        return _nearest_mates(self._pos, self.station, self.passage, alive, world.cave.base1,
                              2.0 * world.scenario.radio.range_m)  # fmt: skip

    # -- actions ---------------------------------------------------------------------------
    def hop_targets(self, world: World, robots: np.ndarray) -> np.ndarray:
        """(N, 7, 3) targets of the hop actions 1..7 of `robots` (NaN elsewhere), centreline.

        A robot's targets follow from its station, passage and frontier only, so they are
        kept per robot under those (exact bytes) and reused while they stay: a robot that held
        or took a panorama asks again from where it stood."""
        out = np.full((world.n, 7, 3), np.nan)
        keys = {i: _targets_key(self.station, self.passage, self._frontier, i)
                for i in robots.tolist()}  # fmt: skip
        miss = [i for i, key in keys.items() if self._hop_memo.get(i, (None,))[0] != key]
        if miss:
            new = self._plan_targets(world, np.array(miss, np.int64))
            for i, t in zip(miss, new, strict=True):
                self._hop_memo[i] = (keys[i], t)
        for i in keys:
            out[i] = self._hop_memo[i][1]
        return out

    def _plan_targets(self, world: World, robots: np.ndarray) -> np.ndarray:
        """(R, 7, 3) hop targets of `robots`, from their stations (no locate again)."""
        return self._targets_at(world, self.station[robots], self.passage[robots],
                                self._frontier[robots])  # fmt: skip

    def _targets_at(
        self, world: World, station: np.ndarray, passage: np.ndarray, frontier: np.ndarray
    ) -> np.ndarray:
        """(R, 7, 3) hop targets from R stations on their passages, with their frontiers."""
        delta = np.empty((station.size, 7))
        delta[:, :6] = HOP_DELTA_M
        has = np.isfinite(frontier) & (np.abs(frontier - station) > 0.5)
        delta[:, 6] = np.clip(np.where(has, frontier - station, 0.0), -self.max_hop_m,
                              self.max_hop_m)  # fmt: skip
        targets = along_stations(
            world.cave,
            np.repeat(station, 7),
            np.repeat(passage, 7),
            delta.ravel(),
            0.0,
            world.robot.radius_m,
        ).reshape(-1, 7, 3)
        targets[~has, 6] = np.nan
        return targets

    def _plan_ahead(self, world: World, in_flight: np.ndarray) -> None:
        """Queue the hop actions of the robots in flight, at their landing, with the World
        (`HopPlanner.plan_ahead`), and keep their targets. When such a robot lands, `refresh`
        finds the same station (and, if no bin opened or closed meanwhile, the same
        frontier), so its mask is planned in a batch with others, not in a call of its own.
        `in_flight`: (N,) bool, the active robots that are busy (`masks` has them at hand)."""
        flying = np.flatnonzero(in_flight & kind_in(world.action, Act.HOP, Act.TRAVEL))
        new = [i for i in flying.tolist()
               if self._ahead_at.get(i, (None,))[0] != world.pending_pos[i].tobytes()]  # fmt: skip
        if not new:
            return
        rows = np.array(new, np.int64)
        land = world.pending_pos[rows]
        station, offset, passage = world.cave.locate(land)
        frontier = self._nearest_open(station, passage)
        targets = self._targets_at(world, station, passage, frontier)
        at = zip(station.tolist(), offset.tolist(), passage.tolist(), strict=True)
        for r, (i, loc) in enumerate(zip(new, at, strict=True)):
            self._ahead_at[i] = (land[r].tobytes(), *loc)
            self._hop_memo[i] = (_targets_key(station, passage, frontier, r), targets[r])
        flat = targets.reshape(-1, 3)
        ok = np.isfinite(flat).all(axis=1)
        world.planner.plan_ahead(np.repeat(land, 7, axis=0)[ok], flat[ok],
                         np.repeat(world.usable_fuel(rows), 7)[ok])  # fmt: skip

    def masks(self, world: World) -> tuple[np.ndarray, np.ndarray]:
        """(N, N_ACTIONS) int8 feasibility mask and the (N, 7, 3) hop targets behind it."""
        n = world.n
        mask = np.zeros((n, N_ACTIONS), np.int8)
        mask[:, HOLD] = 1
        free = world.free  # a property computed afresh: read once
        active = world.status == ACTIVE
        stowed = free & (world.status == STOWED)
        act = np.flatnonzero(free & active)
        targets = self.hop_targets(world, act)
        if self.exact_masks:
            self._plan_ahead(world, active & ~free)
        if act.size:
            if self.exact_masks:
                hops = world.hops_feasible(np.repeat(act, 7), targets[act].reshape(-1, 3))
                mask[act, 1:8] = hops.reshape(-1, 7)
            else:  # cheap: the chosen hop is planned (and refused if need be) in decode
                mask[act, 1:8] = np.isfinite(targets[act]).all(axis=2)
            mask[act, PANORAMA] = 1
        st = np.flatnonzero(stowed)
        if st.size:  # (none once the team is down)
            mask[st, DESCEND] = world.descent_feasible(st)
        return mask, targets

    def decode_discrete(
        self, world: World, choice: np.ndarray, mask: np.ndarray, targets: np.ndarray
    ) -> tuple[Actions, np.ndarray]:
        """World orders for discrete choices (N,) (-1: no action given). Returns the orders and
        (N,) bool: the choice was not carried out (infeasible for a free robot, which holds
        instead; not hold for a busy one, which carries on)."""
        n = world.n
        actions = Actions.none(n)
        # Only the free robots given a choice get an order (usually one a step): work on them.
        free = world.free
        go = np.flatnonzero(free & (choice >= 0))
        c = choice[go]  # a copy: the caller's choices stay
        ok = mask[go, c] != 0
        # A busy robot's only action is hold: any other order to it is outside its mask, is
        # not carried out (it goes on with its macro-action) and is reported like any other.
        refused = ~free & (choice > HOLD)
        refused[go[~ok]] = True
        c[~ok] = HOLD
        is_hop = np.flatnonzero((c >= 1) & (c <= 7))  # rows of go
        if is_hop.size and not self.exact_masks:
            hop = go[is_hop]
            ok = world.hops_feasible(hop, targets[hop, c[is_hop] - 1])
            refused[hop[~ok]] = True
            c[is_hop[~ok]] = HOLD
            is_hop = is_hop[ok]
        # The orders by table, as `Actions.set` per kind would give them (fewer array calls):
        # holds last `hold_s`, the other kinds have no duration, hops go to their target.
        actions.kind[go] = _ORDER_KIND[c]
        actions.duration_s[go] = np.where(c == HOLD, self.hold_s, 0.0)
        hop = go[is_hop]
        actions.target[hop] = targets[hop, c[is_hop] - 1]
        return actions, refused

    def decode_box(
        self, world: World, a: np.ndarray, given: np.ndarray
    ) -> tuple[Actions, np.ndarray]:
        """World orders for continuous actions (N, 3) (rows with `given` False: none)."""
        n = world.n
        actions = Actions.none(n)
        refused = np.zeros(n, bool)
        a = np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0)
        free = world.free
        go = free & given
        scan = a[:, 2] > 0.0
        # A scan or a hop of 0.5 m or more given to a busy robot is not carried out: reported.
        refused |= given & ~free & (scan | (np.abs(a[:, 0] * self.max_hop_m) >= 0.5))
        stowed = go & (world.status == STOWED)
        active = go & (world.status == ACTIVE)
        st = np.flatnonzero(stowed & scan)
        ok = world.descent_feasible(st)
        actions.set(st[ok], Act.DESCEND)
        refused[st[~ok]] = True
        actions.set(np.flatnonzero(active & scan), Act.PANORAMA)
        delta = a[:, 0] * self.max_hop_m
        hop = np.flatnonzero(active & ~scan & (np.abs(delta) >= 0.5))
        if hop.size:
            spec = world.cave.spec
            half = max(0.5 * spec.floor_fraction * spec.width_m - 0.3, 0.0)
            tgt = along_passage(world.cave, world.pos[hop], delta[hop], a[hop, 1] * half,
                                world.robot.radius_m)  # fmt: skip
            ok = world.hops_feasible(hop, tgt)
            actions.set(hop[ok], Act.HOP, tgt[ok])
            refused[hop[~ok]] = True
        hold = go & (actions.kind == Act.NONE)
        actions.set(np.flatnonzero(hold), Act.HOLD, duration_s=self.hold_s)
        return actions, refused


def into_box(o: np.ndarray) -> np.ndarray:
    """(N, OBS_DIM) observations into their box, in place: what
    `np.clip(np.nan_to_num(o, nan=0.0, posinf=0.0, neginf=0.0), OBS_LOW, OBS_HIGH)` gives,
    in three ufunc calls without the two functions' Python-level argument handling (2-3x
    faster on a (36, 20) array, a few per cent of a decision; `benchmarks/bench_env.py`
    prints both)."""
    np.copyto(o, 0.0, where=~np.isfinite(o))
    return np.minimum(np.maximum(o, OBS_LOW, out=o), OBS_HIGH, out=o)


@njit(cache=True, nogil=True)
def _nearest_mates(pos, station, passage, alive, base1, far):
    """`Observer._mates` for all robots in one pass over the pairs: for each robot i, the
    distance to the nearest alive j != i on its passage whose station is more than 1e-6 m
    ahead (ahead) or not (behind, which Base 1 also bounds), capped at `far`. Squared
    distances are summed (dx^2 + dy^2) + dz^2, as np.linalg.norm sums them, and rooted after
    the minimum (the same numbers: the root is monotonic)."""
    n = pos.shape[0]
    ahead = np.empty(n)
    behind = np.empty(n)
    for i in range(n):
        a2 = np.inf
        b2 = np.inf
        for j in range(n):
            if j == i or not alive[j] or passage[j] != passage[i]:
                continue
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            ds = station[j] - station[i]
            if ds > 1e-6:
                a2 = min(a2, d2)
            elif ds <= 1e-6:  # (a NaN station is neither)
                b2 = min(b2, d2)
        bx = pos[i, 0] - base1[0]
        by = pos[i, 1] - base1[1]
        bz = pos[i, 2] - base1[2]
        ahead[i] = min(np.sqrt(a2), far)
        behind[i] = min(min(np.sqrt(b2), np.sqrt(bx * bx + by * by + bz * bz)), far)
    return ahead, behind
