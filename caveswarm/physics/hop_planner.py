"""The mesh-checked hop planner: minimum-delta-v hops whose whole arc stays in free space.

For each hop, candidate apex caps under the ceiling over the plan line give closed-form arcs
(`physics.ballistics`); they are checked against the mesh cheapest first, in stages batched
over all hops (`physics.hop_check`), and the cheapest that passes is the plan
(`physics.hop_plan.HopPlan`).
"""

from __future__ import annotations

from dataclasses import fields
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.ballistics import arc_feasible, arc_z_m, capped_arc, flight_time_s, free_arc
from caveswarm.physics.body import SphereX, gravity_mps2
from caveswarm.physics.hop_check import _frozen, _group_starts, _unit_grid, check_arcs
from caveswarm.physics.hop_plan import (
    _BLOCKED,
    _CEILING,
    _OFF_FLOOR,
    _OK,
    _SPEED,
    CaveLike,
    HopConfig,
    HopPlan,
    _as_points,
    _fill_plan,
    _fuel,
    _geometry,
)

__all__ = ["plan_hops"]

# Hops per batch of the mesh check: about 0.1 MB of temporaries each, so a team's travels
# (tens of thousands of legs) stay within a few hundred MB.
_PLAN_BLOCK = 2048
# Left of a horizontal unit vector u: (-u_y, u_x, u_z = 0).
_LEFT_PERM = np.array([1, 0, 2])
_LEFT_SIGN = np.array([-1.0, 1.0, 1.0])
_PLUS_MINUS = np.array([1.0, -1.0])[None, :, None]
_NEAR_DROP_M = np.array([0.0, 0.05, 0.15])[None, :]
_STEEP_FRAC = np.array([1 / 3, 2 / 3, 1.0])[None, :]


@lru_cache(maxsize=16)
def _ladder_frac(n_candidates: int) -> np.ndarray:
    """Ladder of apex caps between h_lo (0) and h_hi (1) (read-only)."""
    # Denser near low arcs, which tight tubes need.
    return _frozen(np.linspace(1.0, 0.0, n_candidates - 3)[1:] ** 1.5)


def plan_hops(
    cave: CaveLike,
    start: ArrayLike,
    target: ArrayLike,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    g: float | None = None,
    config: HopConfig | None = None,
    target_on_floor: ArrayLike = True,
) -> HopPlan:
    """Plan K minimum-delta-v hops whose whole arc stays in the cave's free space.

    Args:
        cave: a `caveswarm.cave.Cave` (or anything with floor_z, ceiling_z, clearance,
            occluded).
        start, target: (K,3) robot centres (m). Floor targets must be resting positions
            (floor_z + r within ``floor_tol_m``); pass ``target_on_floor=False`` for a point
            in free space (a relay perch, a skylight rim).
        fuel_kg: (K,) propellant on board (default: the robot's full load).
        g: gravity (m/s^2); default from ``cave.spec.body``.

    Method: apex caps between the target height and the highest ceiling over the straight
    plan line (minus r and margin) give candidate arcs (the unconstrained optimum, arcs just
    under the lowest ceiling over the line, a ladder down to flat arcs, and three arcs steeper
    than the optimum for obstacles on the floor). Each is solved in closed form
    (`ballistic_min_dv`), repeats are dropped, candidates are sorted by delta-v per hop, and
    in stages the cheapest unchecked candidates of every unresolved hop (in the first stage
    up to the one likely to pass, see `_first_widths`; then `_stage_width`) are checked in one
    batched call: clearance >= r + margin (ramped in the contact zones) at the samples and no
    occlusion on the chords between them (see `check_arcs`). The cheapest candidate passing
    is the hop.
    """
    robot = robot or SphereX()
    cfg = config or HopConfig()
    g = float(gravity_mps2(cave.spec.body) if g is None else g)  # type: ignore[attr-defined]
    start = _as_points(start, "start")
    target = _as_points(target, "target")
    if start.shape != target.shape:
        raise ConfigError("target", target.shape, f"must match start shape {start.shape}")
    K = len(start)
    r = robot.radius_m
    fuel = _fuel(fuel_kg, K, robot)
    if K > _PLAN_BLOCK:  # hops are planned one by one: blocks bound the temporaries
        on = np.broadcast_to(np.asarray(target_on_floor, dtype=bool), (K,))
        parts = [
            plan_hops(cave, start[sl], target[sl], fuel[sl], robot, g, cfg, on[sl])
            for sl in (slice(lo, lo + _PLAN_BLOCK) for lo in range(0, K, _PLAN_BLOCK))
        ]
        return HopPlan(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(HopPlan))
        )
    d, R, u = _geometry(start, target)
    dz = d[:, 2]
    left = u[:, _LEFT_PERM] * _LEFT_SIGN
    reason = np.zeros(K, dtype=np.int8)

    if isinstance(target_on_floor, bool):
        on_floor = np.full(K, target_on_floor)
    else:
        on_floor = np.broadcast_to(np.asarray(target_on_floor, dtype=bool), (K,))
    if on_floor.any():
        fz = np.asarray(cave.floor_z(target[:, :2]), dtype=float)
        off = on_floor & ~(np.abs(target[:, 2] - (fz + r)) <= cfg.floor_tol_m)
        reason[off] = _OFF_FLOOR

    h_lo, h_min, h_hi, ceil = _apex_range(cave, start, d, left, r, cfg, reason)
    free, cand, cost = _candidate_arcs(R, dz, h_lo, h_min, h_hi, g, cfg)
    order = np.argsort(cost, axis=1, kind="stable")

    chosen = np.full((4, K), np.nan)  # vx, vz, t and apex of the chosen arcs
    pending = reason == _OK
    any_ceiling = np.zeros(K, dtype=bool)
    any_tried = np.zeros(K, dtype=bool)
    n_live = np.isfinite(cost).sum(axis=1)  # admissible candidates sort first
    done = np.zeros(K, dtype=np.int64)  # candidates checked (and failed) per hop
    width = _first_widths(start[:, 2], ceil, cand[1], cand[2], order, n_live, g, r, cfg)
    first = True
    while True:
        rows = (pending & (n_live > done)).nonzero()[0]
        if rows.size == 0:
            break
        done_rows = done[rows]
        n_left = n_live[rows] - done_rows
        if first:
            w = np.minimum(width[rows], n_left)
        else:
            w = np.minimum(_stage_width(rows.size, int(n_left.max())), n_left)
        # (row, step) pairs: the next w candidates of each row, cheapest first.
        pair = (np.arange(int(w.max())) < w[:, None]).nonzero()
        pr = rows[pair[0]]
        pc = order[pr, done_rows[pair[0]] + pair[1]]
        arc_vx, arc_vz, arc_t = cand[:3, pr, pc]
        ok, ceil_fail, end_bad = check_arcs(
            cave, start[pr], target[pr], u[pr], left[pr],
            arc_vx, arc_vz, arc_t, g, r, cfg, check_end=first, hop=pair[0],
        )  # fmt: skip
        if end_bad.any():  # only in the first stage
            bad_rows = pr[end_bad]
            reason[bad_rows] = np.where(on_floor[bad_rows], _OFF_FLOOR, _BLOCKED)
            pending[bad_rows] = False
        any_tried[rows] = True
        any_ceiling[pr[ceil_fail]] = True
        hit = ok.nonzero()[0]
        hit = hit[_group_starts(pair[0][hit])]  # the cheapest that passed, per hop
        good = pr[hit]
        chosen[:, good] = cand[:, good, pc[hit]]
        pending[good] = False
        done[rows] += w
        first = False

    rest = pending.nonzero()[0]
    if rest.size:
        no_speed = ~any_tried[rest]
        free_fast = np.zeros(rest.size, dtype=bool)
        if no_speed.any():
            free_fast = np.hypot(free[0][rest], free[1][rest]) > cfg.max_launch_speed_mps
        reason[rest] = np.where(
            no_speed & free_fast,
            _SPEED,
            np.where(any_ceiling[rest] | ~any_tried[rest], _CEILING, _BLOCKED),
        )
    return _fill_plan(start, target, u, *chosen, reason, g, fuel, robot, cfg)


# Candidate checks per stage of `plan_hops` after the first, shared out among the hops left.
_STAGE_CHECKS = 16


def _first_widths(start_z, ceil, cvz, ct, order, n_live, g, r, cfg: HopConfig):
    """Candidates per hop (K,) checked in the first stage of `plan_hops`: up to the
    cheapest whose arc stays under the ceiling heights ``ceil`` (K, m) sampled over the plan
    line (minus r and margin), at most _STAGE_CHECKS.

    Only a guess of which candidate will pass (the arc check decides), but a good one: a
    long hop whose optimum rises into a roof lower over part of the line fails arc after
    arc, and checking the arcs up to the likely one now saves a whole later stage. The plan
    is the same either way: every cheaper candidate is checked too.
    """
    tau = ct[:, :, None] * _unit_grid(ceil.shape[1])  # (K, C, m): times over the line
    rise = arc_z_m(0.0, cvz[:, :, None], tau, g)  # above the launch
    room = ceil - (start_z + r + cfg.margin_m)[:, None]
    under = (rise <= room[:, None, :]).all(axis=2)  # NaN arcs are never under
    under = under[np.arange(len(order))[:, None], order]  # in the order of cost
    under &= np.arange(order.shape[1]) < n_live[:, None]
    return np.minimum(under.argmax(axis=1), _STAGE_CHECKS - 1) + 1


def _stage_width(n_hops: int, n_left: int) -> int:
    """Candidates checked per hop in a later stage of `plan_hops` (``n_left``: most left).

    A stage costs a fixed round of numpy work and cave queries; each candidate costs its
    rays. So the few hops left check several candidates per stage (their clearance still
    one at a time, see `_clearance_slack`); many hops left, one each. The plan is the same
    either way: the cheapest passing candidate wins.
    """
    return max(1, min(n_left, _STAGE_CHECKS // n_hops))


def _apex_range(cave: CaveLike, start, d, left, r, cfg: HopConfig, reason):
    """Bounds (h_lo, h_min, h_hi) (K,) of the apex cap above the launch (m) and the ceiling
    heights (K, n_line_samples) over the line they come from (m); marks hops off
    the cave's plan (BLOCKED) and under too low a ceiling (CEILING_TOO_LOW) in ``reason``.

    Ceiling over two lines beside the straight plan line at the robot's half-width (arched
    roofs are lower off-centre, so these bound the line between them); NaN where a line
    leaves the cave footprint. Only a first guess of the apex cap: the arc check decides.
    h_lo: the target height (or the launch's); h_min / h_hi: under the lowest / highest
    ceiling over the line, minus r, margin and the faceting allowance."""
    K = len(start)
    m = cfg.n_line_samples
    line = start[:, None, :2] + d[:, None, :2] * _unit_grid(m)[None, :, None]
    side = left[:, None, :2] * (r + cfg.margin_m) * _PLUS_MINUS  # (K, 2, 2): +side, -side
    lines = line[:, None] + side[:, :, None, :]  # (K, 2, m, 2)
    ceil = np.asarray(cave.ceiling_z(lines.reshape(-1, 2)), dtype=float).reshape(K, 2, m)
    ceil = np.minimum(ceil[:, 0], ceil[:, 1])  # (NaN where either side leaves the cave)
    gone = np.isnan(ceil)
    reason[(reason == _OK) & gone.any(axis=1)] = _BLOCKED
    ceil = np.where(gone, -np.inf, ceil) - cfg.ceiling_allowance_m
    top = np.array([ceil.max(axis=1), ceil.min(axis=1)])
    h_hi, h_min = top - r - cfg.margin_m - start[:, 2]
    h_lo = np.maximum(d[:, 2], 0.0)
    reason[(reason == _OK) & (h_hi < h_lo - 1e-9)] = _CEILING
    return h_lo, h_min, h_hi, ceil


def _candidate_arcs(R, dz, h_lo, h_min, h_hi, g, cfg: HopConfig):
    """Candidate arcs of K hops: the free optimum (vx, vz, apex) (K,), the candidates'
    vx, vz, t and apex as one array (4, K, C + 3) and their launch speed as a cost (inf: not
    admissible).

    Caps: the optimum under h_hi; just under the lowest ceiling (faceted arched roofs are a
    few cm closer to the apex than straight above it); a ladder down to the flattest arc;
    then three arcs steeper than the optimum, up to the ceiling, to clear floor obstacles."""
    K, C = len(R), cfg.n_candidates
    caps = np.empty((K, C + 3))
    caps[:, 0] = h_hi
    near = np.maximum(h_min[:, None] - _NEAR_DROP_M, h_lo[:, None])
    np.minimum(near, h_hi[:, None], out=caps[:, 1:4])
    caps[:, 4:C] = h_lo[:, None] + (h_hi - h_lo)[:, None] * _ladder_frac(C)
    np.maximum(caps[:, :C], (h_lo + 1e-6 * (R > 0))[:, None], out=caps[:, :C])
    free = free_arc(R, dz, g)
    vx_f, vz_f, apex_f = free
    t_f = flight_time_s(vz_f, dz, g)
    caps[:, C:] = apex_f[:, None] + (h_hi - apex_f)[:, None] * _STEEP_FRAC
    # As `ballistics.min_speed_arc`: the capped arc where the optimum rises above the cap, and
    # always for the steep arcs (exact caps).
    Rc, dzc = R[:, None], dz[:, None]
    vx_c, vz_c, t_c = capped_arc(Rc, dzc, caps, g)
    limited = apex_f[:, None] > caps
    limited[:, C:] = True
    cand = np.where(limited, np.array([vx_c, vz_c, t_c, np.maximum(caps, 0.0)]),
                    np.array([vx_f, vz_f, t_f, apex_f])[:, :, None])  # fmt: skip
    ok = arc_feasible(Rc, dzc, caps, cand[2])
    ok[:, C:] &= (apex_f < h_hi)[:, None]
    v0 = np.hypot(cand[0], cand[1])
    ok &= v0 <= cfg.max_launch_speed_mps
    # Repeats: every cap at or above the optimum's apex gives the free optimum, and equal
    # caps give equal arcs. A repeat passes or fails its check exactly as its first
    # admissible copy, which sorts first (equal cost, and the sort is stable): checking it
    # again would only cost time.
    arc = np.where(limited, caps, np.inf)
    same = arc[:, :, None] == arc[:, None, :]  # [k, i, j]
    repeat = (same & _earlier(caps.shape[1]) & ok[:, None, :]).any(axis=2)
    return free, cand, np.where(ok & ~repeat, v0, np.inf)


@lru_cache(maxsize=4)
def _earlier(n: int) -> np.ndarray:
    """(n, n) bool: [i, j] is j < i (read-only)."""
    return _frozen(np.tri(n, k=-1, dtype=bool))
