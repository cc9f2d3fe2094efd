"""Observation and action spaces of the caveswarm environment, and the maps to and from the World.

Observation: one float32 vector per agent (a mobile robot), `OBS_DIM` components, always inside
`observation_box()` (every component is clipped into its range; no NaN, no inf). Stations are
along the robot's own passage (m from its start, the skylight end on the main passage);
"ahead" is the direction of increasing station.

| # | name | meaning (units) | range |
|---|---|---|---|
| 0 | station_frac | station along own passage / passage length (-) | [0, 1] |
| 1 | offset_frac | lateral offset from the centreline / half cave width (-) | [-2, 2] |
| 2 | height_frac | (z - Base 1 z) / shaft depth (-); 1 on the rim, ~0 in the tube | [-2, 2] |
| 3 | on_surface | 1 if stowed at Base 0 on the rim (must descend first) | {0, 1} |
| 4 | alive | 1 unless failed (a failed robot's vector is all zeros) | {0, 1} |
| 5 | fuel_frac | propellant on board / full load (-) | [-1, 1] |
| 6 | busy_frac | time until free (s) / 600 s | [0, 1] |
| 7 | connected | 1 if it has a radio route to Base 0 | {0, 1} |
| 8 | hops_to_base_frac | links on its route to Base 0 / 32 (1 when disconnected) | [0, 1] |
| 9 | link_count_frac | radio links to other nodes / 8 | [0, 1] |
| 10 | best_link_quality | best packet delivery ratio among its links (0: no link) | [0, 1] |
| 11 | buffered_frac | bytes waiting in its buffer / buffer size | [0, 1] |
| 12 | imaged_ahead | target wall imaged at the resolution within 20 m ahead (-) | [0, 1] |
| 13 | imaged_behind | the same within 20 m behind (-) | [0, 1] |
| 14 | frontier_offset | (station of nearest not-yet-imaged target wall - own) (m) / 100 | [-1, 1] |
| 15 | has_frontier | 1 if its passage has target wall left to image | {0, 1} |
| 16 | mate_ahead_frac | distance to the nearest teammate ahead (m) / radio range | [0, 2] |
| 17 | mate_behind_frac | distance to nearest teammate or Base 1 behind (m) / radio range | [0, 2] |
| 18 | delivered_frac | team: target wall delivered to Base 0 (-) | [0, 1] |
| 19 | time_frac | mission clock / mission time limit (-) | [0, 1] |

Discrete actions (default), `N_ACTIONS` = 10:

| # | name          | order given to the World                                                  |
|---|---------------|---------------------------------------------------------------------------|
| 0 | hold          | HOLD for `hold_s` (10 s) and relay; a busy robot's only action            |
| 1 | fwd_3m        | HOP 3 m ahead along its passage (centreline, clamped to the passage end)  |
| 2 | fwd_10m       | HOP 10 m ahead                                                            |
| 3 | fwd_25m       | HOP 25 m ahead                                                            |
| 4 | back_3m       | HOP 3 m back                                                              |
| 5 | back_10m      | HOP 10 m back                                                             |
| 6 | back_25m      | HOP 25 m back                                                             |
| 7 | frontier      | HOP toward the nearest not-yet-imaged target wall (at most 25 m)          |
| 8 | panorama      | PANORAMA (60 s turret turn)                                               |
| 9 | descend       | DESCEND the skylight (only from the rim)                                  |

The mask (int8, 1 = feasible now) is exact by default (`exact_masks=True`): it is the
World's own answer (`World.hops_feasible`: its memoised hop planner against the propellant, the
cave's ceiling and any rock fall; `World.descent_feasible`), so the chosen hop is not planned
again when it is ordered. A busy robot may only `hold` (the World ignores orders to busy
robots). With `exact_masks=False` (one hop plan per chosen hop instead of seven per free robot)
hops are masked only where they have no target; a chosen hop the World would refuse is caught
before it is sent.
An action outside the mask is not sent: the robot holds and `infos` says so.

Continuous actions (`action_type="box"`): Box([-1, -1, -1], [1, 1, 1]):
`[along, lateral, scan]`: `along * max_hop_m` (25 m) along the passage and `lateral` times the
usable half floor width; `scan > 0` takes a panorama instead (on the rim: descends). A hop
shorter than 0.5 m is a hold. Infeasible hops become holds, reported in `infos`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from caveswarm.sim.actions import Act, Actions, along_passage
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

OBS_NAMES = (
    "station_frac", "offset_frac", "height_frac", "on_surface", "alive", "fuel_frac",
    "busy_frac", "connected", "hops_to_base_frac", "link_count_frac", "best_link_quality",
    "buffered_frac", "imaged_ahead", "imaged_behind", "frontier_offset", "has_frontier",
    "mate_ahead_frac", "mate_behind_frac", "delivered_frac", "time_frac",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)
OBS_LOW = np.array([0, -2, -2, 0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0], np.float32)
OBS_HIGH = np.array([1, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 1, 1], np.float32)

ACTION_NAMES = (
    "hold", "fwd_3m", "fwd_10m", "fwd_25m", "back_3m", "back_10m", "back_25m", "frontier",
    "panorama", "descend",
)  # fmt: skip
N_ACTIONS = len(ACTION_NAMES)
HOLD, FRONTIER, PANORAMA, DESCEND = 0, 7, 8, 9
HOP_DELTA_M = np.array([3.0, 10.0, 25.0, -3.0, -10.0, -25.0])  # actions 1..6

BUSY_SCALE_S = 600.0
HOPS_SCALE = 32.0
LINKS_SCALE = 8.0
FRONTIER_SCALE_M = 100.0
WINDOW_M = 20.0
BIN_M = 1.0
# A bin counts as imaged once this fraction of its target wall is imaged at the resolution.
FRONTIER_DONE_FRAC = 0.9


def observation_box() -> spaces.Box:
    return spaces.Box(OBS_LOW.copy(), OBS_HIGH.copy(), dtype=np.float32)


def discrete_action_space() -> spaces.Discrete:
    return spaces.Discrete(N_ACTIONS)


def box_action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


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
        area = np.bincount(face_bin, world.coverage.area_m2[faces], minlength=int(n_bins.sum()))
        return cls(offset, n_bins, length, face_bin, faces, area)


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
        self._map_updates: int | None = None  # the world's map_updates last read
        self._pos: np.ndarray | None = None  # robot positions last read
        self.refresh(world)

    # -- per-step world summaries ----------------------------------------------------------
    def refresh(self, world: World) -> None:
        """Re-read what changed: imaged wall per bin (after a map update), robot stations and
        frontiers (after a map update or a move)."""
        b = self.bins
        map_changed = world.map_updates != self._map_updates
        if map_changed:
            self._map_updates = world.map_updates
            ok = world.coverage.best_res_mm2_per_px[b.target_faces] <= world.res_target
            area = world.coverage.area_m2[b.target_faces]
            self.imaged_bin = np.bincount(b.face_bin[ok], area[ok], minlength=b.target_area.size)
            self.imaged_area_m2 = float(self.imaged_bin.sum())
            self.cum_imaged = np.concatenate([[0.0], np.cumsum(self.imaged_bin)])
            self.open_bin = (b.target_area > 0) & (
                self.imaged_bin < FRONTIER_DONE_FRAC * b.target_area)
        if map_changed or self._pos is None or not np.array_equal(world.pos, self._pos):
            self._pos = world.pos.copy()
            self.station, self.offset, self.passage = world.cave.locate(world.pos)
            self._frontier = self._nearest_open()

    def _window(self, lo_m: np.ndarray, hi_m: np.ndarray) -> np.ndarray:
        b = self.bins
        p = self.passage
        lo = b.offset[p] + np.clip(np.floor(lo_m / BIN_M).astype(np.int64), 0, b.n_bins[p])
        hi = b.offset[p] + np.clip(np.floor(hi_m / BIN_M).astype(np.int64), 0, b.n_bins[p])
        tgt = self.cum_target[hi] - self.cum_target[lo]
        img = self.cum_imaged[hi] - self.cum_imaged[lo]
        return np.where(tgt > 0, img / np.maximum(tgt, 1e-12), 1.0)

    def _nearest_open(self) -> np.ndarray:
        """Station (m) of the nearest open bin on each robot's passage (NaN: none)."""
        b = self.bins
        out = np.full(self.station.shape, np.nan)
        for k in np.unique(self.passage):  # passages, not robots or faces
            sel = self.passage == k
            open_b = np.flatnonzero(self.open_bin[b.offset[k] : b.offset[k] + b.n_bins[k]])
            if open_b.size == 0:
                continue
            centre = (open_b + 0.5) * BIN_M
            s = self.station[sel]
            j = np.clip(np.searchsorted(centre, s), 0, centre.size - 1)
            jm = np.maximum(j - 1, 0)
            c1, c0 = centre[j], centre[jm]
            out[sel] = np.where(np.abs(c1 - s) < np.abs(c0 - s), c1, c0)
        return out

    # -- observations ----------------------------------------------------------------------
    def observe(self, world: World) -> np.ndarray:
        """(N, OBS_DIM) float32, row i for robot i (see the module table)."""
        n = world.n
        spec = world.cave.spec
        b = self.bins
        o = np.zeros((n, OBS_DIM), np.float64)
        alive = world.status != FAILED
        o[:, 0] = self.station / np.maximum(b.length_m[self.passage], 1e-9)
        o[:, 1] = self.offset / (0.5 * spec.width_m)
        depth = max(float(world.cave.base0[2] - world.cave.base1[2]), 1e-9)
        o[:, 2] = (world.pos[:, 2] - world.cave.base1[2]) / depth
        o[:, 3] = world.status == STOWED
        o[:, 4] = alive
        o[:, 5] = world.fuel_kg / max(world.robot.propellant_kg, 1e-12)
        o[:, 6] = np.maximum(world.busy_until - world.t, 0.0) / BUSY_SCALE_S
        links, routes = world.links()
        hops = routes.hops[2:]
        o[:, 7] = hops >= 0
        o[:, 8] = np.where(hops >= 0, hops / HOPS_SCALE, 1.0)
        count = np.zeros(world.n_total)
        best = np.zeros(world.n_total)
        if links.n_links:
            pairs = links.pairs.ravel()
            count = np.bincount(pairs, minlength=world.n_total).astype(np.float64)
            np.maximum.at(best, pairs, np.repeat(links.quality, 2))
        o[:, 9] = count[2:] / LINKS_SCALE
        o[:, 10] = best[2:]
        o[:, 11] = world.transport.buffered()[2:] / max(
            float(world.scenario.radio.buffer_bytes), 1.0
        )
        o[:, 12] = self._window(self.station, self.station + WINDOW_M)
        o[:, 13] = self._window(self.station - WINDOW_M, self.station)
        has = np.isfinite(self._frontier)
        o[:, 14] = np.where(has, (np.nan_to_num(self._frontier) - self.station), 0.0)
        o[:, 14] /= FRONTIER_SCALE_M
        o[:, 15] = has
        ahead, behind = self._mates(world, alive)
        rng_m = world.scenario.radio.range_m
        o[:, 16] = ahead / rng_m
        o[:, 17] = behind / rng_m
        o[:, 18] = world.delivered_fraction
        o[:, 19] = world.t / world.scenario.mission.time_limit_s
        o[~alive] = 0.0
        np.clip(np.nan_to_num(o, nan=0.0, posinf=0.0, neginf=0.0), OBS_LOW, OBS_HIGH, out=o)
        return o.astype(np.float32)

    def _mates(self, world: World, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) to the nearest alive teammate ahead and behind on the same passage
        (bases count as behind); 2 radio ranges when there is none."""
        far = 2.0 * world.scenario.radio.range_m
        s, p = self.station, self.passage
        d = np.linalg.norm(world.pos[:, None, :] - world.pos[None, :, :], axis=2)
        same = (p[:, None] == p[None, :]) & alive[None, :] & ~np.eye(world.n, dtype=bool)
        ds = s[None, :] - s[:, None]
        ahead = np.where(same & (ds > 1e-6), d, np.inf).min(axis=1, initial=np.inf)
        behind = np.where(same & (ds <= 1e-6), d, np.inf).min(axis=1, initial=np.inf)
        base = np.linalg.norm(world.pos - world.cave.base1, axis=1)
        behind = np.minimum(behind, base)
        return np.minimum(ahead, far), np.minimum(behind, far)

    # -- actions ---------------------------------------------------------------------------
    def hop_targets(self, world: World, robots: np.ndarray) -> np.ndarray:
        """(N, 7, 3) targets of the hop actions 1..7 of `robots` (NaN elsewhere), centreline."""
        out = np.full((world.n, 7, 3), np.nan)
        if robots.size == 0:
            return out
        delta = np.empty((robots.size, 7))
        delta[:, :6] = HOP_DELTA_M
        fr = self._frontier[robots]
        has = np.isfinite(fr) & (np.abs(fr - self.station[robots]) > 0.5)
        delta[:, 6] = np.clip(np.where(has, fr - self.station[robots], 0.0), -self.max_hop_m,
                              self.max_hop_m)
        out[robots] = along_passage(world.cave, np.repeat(world.pos[robots], 7, axis=0),
                                    delta.ravel(), 0.0, world.robot.radius_m).reshape(-1, 7, 3)
        out[robots[~has], 6] = np.nan
        return out

    def masks(self, world: World) -> tuple[np.ndarray, np.ndarray]:
        """(N, N_ACTIONS) int8 feasibility mask and the (N, 7, 3) hop targets behind it."""
        n = world.n
        mask = np.zeros((n, N_ACTIONS), np.int8)
        mask[:, HOLD] = 1
        free = world.free
        stowed = free & (world.status == STOWED)
        act = np.flatnonzero(free & (world.status == ACTIVE))
        targets = self.hop_targets(world, act)
        if act.size:
            if self.exact_masks:
                hops = world.hops_feasible(np.repeat(act, 7), targets[act].reshape(-1, 3))
                mask[act, 1:8] = hops.reshape(-1, 7)
            else:  # cheap: the chosen hop is planned (and refused if need be) in decode
                mask[act, 1:8] = np.isfinite(targets[act]).all(axis=2)
            mask[act, PANORAMA] = 1
        st = np.flatnonzero(stowed)
        mask[st, DESCEND] = world.descent_feasible(st)
        return mask, targets

    def decode_discrete(
        self, world: World, choice: np.ndarray, mask: np.ndarray, targets: np.ndarray
    ) -> tuple[Actions, np.ndarray]:
        """World orders for discrete choices (N,) (-1: no action given). Returns the orders and
        (N,) bool: the choice was infeasible and became a hold."""
        n = world.n
        actions = Actions.none(n)
        free = world.free
        given = choice >= 0
        c = np.where(given, choice, HOLD)
        feasible = mask[np.arange(n), c].astype(bool)
        refused = given & free & ~feasible
        c = np.where(feasible, c, HOLD)
        go = free & given
        hold = np.flatnonzero(go & (c == HOLD))
        actions.set(hold, Act.HOLD, duration_s=self.hold_s)
        hop = np.flatnonzero(go & (c >= 1) & (c <= 7))
        if hop.size and not self.exact_masks:
            ok = world.hops_feasible(hop, targets[hop, c[hop] - 1])
            refused[hop[~ok]] = True
            c[hop[~ok]] = HOLD
            actions.set(hop[~ok], Act.HOLD, duration_s=self.hold_s)
            hop = hop[ok]
        if hop.size:
            actions.set(hop, Act.HOP, targets[hop, c[hop] - 1])
        actions.set(np.flatnonzero(go & (c == PANORAMA)), Act.PANORAMA)
        actions.set(np.flatnonzero(go & (c == DESCEND)), Act.DESCEND)
        return actions, refused

    def decode_box(
        self, world: World, a: np.ndarray, given: np.ndarray
    ) -> tuple[Actions, np.ndarray]:
        """World orders for continuous actions (N, 3) (rows with `given` False: none)."""
        n = world.n
        actions = Actions.none(n)
        refused = np.zeros(n, bool)
        a = np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0)
        go = world.free & given
        scan = a[:, 2] > 0.0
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
