"""The mesh check of planned arcs: sample each arc, cast occlusion rays along and around its
chords and from its landing point, and probe exact clearance at a few samples.

`check_arcs` answers, for K candidate arcs at once, which stay in the cave's free space with
the robot's radius and margin (ramped in the contact zones, `HopConfig`), and why the others
fail (rock above the robot or below it). The planner (`physics.hop_planner`) calls it stage by
stage on the cheapest candidates.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from caveswarm.physics.ballistics import arc_vz_mps_nb, arc_z_m_nb
from caveswarm.physics.hop_plan import CaveLike


def _end_ray_dirs() -> np.ndarray:
    az = np.arange(16) * (np.pi / 8.0)
    rings = [
        np.column_stack([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.full(16, np.sin(el))])
        for el in np.deg2rad([-60.0, -40.0, -20.0, 0.0, 40.0])
    ]
    return np.vstack([[[0.0, 0.0, -1.0]], *rings])


_END_RAYS = _end_ray_dirs()
# Ring of 8 chords around each centre chord, at angles k pi/4 from the left side vector
# towards up; the roof-side and floor-side members classify a failure (ceiling or obstacle).
_RING_ANG = np.arange(8) * (np.pi / 4.0)
_RING_COS_SIN = np.array([np.cos(_RING_ANG), np.sin(_RING_ANG)])  # (2, 8)
_RING_UP = (np.sin(_RING_ANG) > 0.3)[None, :]
_RING_DOWN = (np.sin(_RING_ANG) < -0.3)[None, :]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)  # shared by every call: must never be written
    return a


@lru_cache(maxsize=16)
def _unit_grid(n: int) -> np.ndarray:
    """n equal steps over [0, 1] (read-only)."""
    return _frozen(np.linspace(0.0, 1.0, n))


@lru_cache(maxsize=16)
def _clearance_index(n_samples: int, n_clearance: int) -> np.ndarray:
    """Interior arc samples checked with exact clearance: evenly spread (read-only)."""
    m = min(n_clearance, n_samples - 2)
    return _frozen(np.round(np.linspace(0, n_samples - 1, m + 2)[1:-1]).astype(int))


def _group_starts(hop: np.ndarray) -> np.ndarray:
    """Bool (K,): which rows open a group of ``hop`` (ids in order, each group contiguous)."""
    first = np.empty(len(hop), dtype=bool)
    first[:1] = True
    np.not_equal(hop[1:], hop[:-1], out=first[1:])
    return first


def check_arcs(
    cave: CaveLike, start, target, u, left, vx, vz, t, g, r, cfg, check_end=False, hop=None
):
    """Check arcs against the mesh. Returns (ok, ceiling_fail, end_bad), bool arrays (K,);
    ``u`` (K,3) is the horizontal unit vector along each hop, ``left`` the one left of it;
    ``ceiling_fail`` marks failed arcs whose first failure is on rock above the robot;
    ``end_bad`` (only with ``check_end``) marks arcs to targets where a resting robot would
    overlap rock (within r - contact_tol of it), e.g. beside a boulder.

    ``hop`` (K,) groups several candidate arcs of one hop (ids 0..H-1 in order, each group
    contiguous and cheapest first; default: every arc its own hop). Arcs after the first that passes
    in their group are left undecided (ok and ceiling_fail False): they cannot be chosen.

    The swept robot ball is checked with occlusion rays on the chords between samples: the
    centre chord and a ring of 8 chords offset perpendicular to it by the required clearance,
    which certifies that free ball to within the ring's gaps (~1 cm on a boulder); and
    with exact ``cave.clearance`` at ``n_clearance`` interior samples (only of arcs whose
    chords are all free: the others fail anyway). One ``occluded`` call takes the chords and
    the end rays together.
    """
    K = len(start)
    n = cfg.n_samples
    hop = np.arange(K) if hop is None else hop
    # The end rays depend on the target only: cast them once per hop, from its first arc.
    # A resting robot at the target must not overlap rock (a boulder or wall beside it): rays
    # of length r - contact_tol from the target centre: straight down and 16 azimuths at
    # -60, -40, -20, 0 and +40 deg (they stay clear of a flat floor r below; the steep ones
    # catch a robot perched on the flank of a boulder).
    ends = target[_group_starts(hop)] if check_end else target[:0]
    # Segments: centre chords (K, n-1), ring chords (8, K, n-1), end rays (hops, 81).
    n_chord = K * (n - 1) * 9
    pts, need, seg_a, seg_b = _arc_rays(
        start, target, u, left, vx, vz, t, float(g), float(r), cfg.contact_zone_m,
        cfg.contact_tol_m, cfg.margin_m, _unit_grid(n - 2), _RING_COS_SIN, ends,
        (r - cfg.contact_tol_m) * _END_RAYS,
    )  # fmt: skip
    blocked = np.asarray(cave.occluded(seg_a, seg_b))
    chord_hit = blocked[:n_chord].reshape(9, K, n - 1)  # the centre chord, then its ring
    chord_bad = chord_hit.any(axis=(0, 2))
    if check_end:
        end_bad = blocked[n_chord:].reshape(len(ends), -1).any(axis=1)[hop]
    else:
        end_bad = np.zeros(K, dtype=bool)

    idx = _clearance_index(n, cfg.n_clearance)
    sp = pts[:, idx]
    decided = ~(chord_bad | end_bad)  # chord-free arcs: the clearance decides
    if idx.size:
        slack, decided = _clearance_slack(cave, sp, need[:, idx], decided, hop)
        ok = decided & (slack >= -1e-6).all(axis=1)  # NaN counts as failure; 1 um for rounding
    else:
        slack, ok = np.zeros((K, 0)), decided
    decided = decided | (chord_bad & ~end_bad)  # (a new array: ok may be `decided` itself)
    ceiling_fail = np.zeros(K, dtype=bool)
    rows = (~ok & decided).nonzero()[0]
    if rows.size:
        ceiling_fail[rows] = _failed_at_roof(cave, chord_hit[:, rows], slack[rows], sp[rows])
    return ok, ceiling_fail, end_bad


def _clearance_slack(cave: CaveLike, sp, need, todo, hop):
    """Clearance minus need (m) at the samples ``sp`` (K, m, 3) of the arcs in ``todo``, and
    which arcs got it (the rest: NaN). The arcs of one hop are probed cheapest first; once
    one passes, the others of that hop are skipped (they cannot be chosen)."""
    K = len(sp)
    slack = np.full(need.shape, np.nan)
    probed = np.zeros(K, dtype=bool)
    won = np.zeros(hop[-1] + 1 if K else 0, dtype=bool)  # per hop: an arc passed
    todo = todo.copy()
    while True:
        cand = (todo & ~won[hop]).nonzero()[0]
        if cand.size == 0:
            return slack, probed
        first = cand[_group_starts(hop[cand])]
        need_first = need[first]
        # Only whether the clearance reaches `need` matters: cap the search just beyond it.
        cap = need_first.reshape(-1) + 0.05
        clear = np.asarray(cave.clearance(sp[first].reshape(-1, 3), upto=cap), dtype=float)
        slack_first = clear.reshape(first.size, -1) - need_first
        slack[first] = slack_first
        probed[first] = True
        todo[first] = False
        won[hop[first[(slack_first >= -1e-6).all(axis=1)]]] = True


@njit(cache=True, nogil=True, error_model="numpy")
def _arc_rays(start, target, u, left, vx, vz, t, g, r, zone_m, tol_m, margin_m, grid,
              ring, ends, reach):  # fmt: skip
    """Arc samples, the clearance each needs, and the segments to check, for K arcs.

    Samples (K, n, 3) (m): equal time steps (``grid``, n - 2 of them) plus one at each edge
    of the contact zones (about ``zone_m`` along the arc from launch and landing), so the
    required clearance (K, n) ramps over the zone and not over a whole chord of a long hop:
    from r - contact_tol at the contact points (the ends touch the floor) to r + margin,
    linearly in the distance to the nearer end over the zone.

    Segments (starts, ends) (9 K (n-1) + 81 H, 3): the centre chords between samples (K, n-1),
    then the ring of 8 chords around each, offset by the required clearance along
    cos(a) left + sin(a) up for the ring angles a (``ring`` (2, 8): their cosines and sines)
    (8, K, n-1), ring-major; then from each of the H ``ends``, rays to ``end + reach`` (81, 3).

    The samples are the arc point (`physics.ballistics`) at tau = t frac with launch velocity
    v = (u vx, vz); the contact-zone fractions are zone_m over the launch and landing speeds
    times the flight time (each clipped to [0, 0.5]); "up" is chord x left normalised (the
    direction perpendicular to the chord in the vertical plane of the hop). The tests keep a
    numpy reference of this kernel (tests/physics/test_hop_check.py).
    """
    K = start.shape[0]
    n = grid.shape[0] + 2
    m = K * (n - 1)
    H = ends.shape[0]
    E = reach.shape[0]
    pts = np.empty((K, n, 3))
    need = np.empty((K, n))
    seg_a = np.empty((9 * m + H * E, 3))
    seg_b = np.empty((9 * m + H * E, 3))
    frac = np.empty(n)
    v = np.empty(3)
    up = np.empty(3)
    for i in range(K):
        ti = t[i]
        v[0] = u[i, 0] * vx[i]
        v[1] = u[i, 1] * vx[i]
        v[2] = vz[i]
        tt = np.maximum(ti, 1e-9)
        s0 = np.maximum(np.hypot(vx[i], vz[i]), 1e-9)
        s1 = np.maximum(np.hypot(vx[i], arc_vz_mps_nb(vz[i], ti, g)), 1e-9)
        frac[: n - 2] = grid
        frac[n - 2] = np.minimum(np.maximum(zone_m / (s0 * tt), 0.0), 0.5)
        frac[n - 1] = 1.0 - np.minimum(np.maximum(zone_m / (s1 * tt), 0.0), 0.5)
        frac.sort()
        for j in range(n):
            tau = ti * frac[j]
            d0 = 0.0
            d1 = 0.0
            pts[i, j, 0] = start[i, 0] + v[0] * tau
            pts[i, j, 1] = start[i, 1] + v[1] * tau
            pts[i, j, 2] = arc_z_m_nb(start[i, 2], v[2], tau, g)
            for k in range(3):
                e0 = pts[i, j, k] - start[i, k]
                e1 = pts[i, j, k] - target[i, k]
                d0 += e0 * e0
                d1 += e1 * e1
            d_end = np.minimum(np.sqrt(d0), np.sqrt(d1))
            ramp = np.minimum(np.maximum(d_end / zone_m, 0.0), 1.0)
            need[i, j] = (r - tol_m) + (margin_m + tol_m) * ramp
        for j in range(n - 1):
            c0 = pts[i, j + 1, 0] - pts[i, j, 0]
            c1 = pts[i, j + 1, 1] - pts[i, j, 1]
            c2 = pts[i, j + 1, 2] - pts[i, j, 2]
            up[0] = c1 * left[i, 2] - c2 * left[i, 1]
            up[1] = c2 * left[i, 0] - c0 * left[i, 2]
            up[2] = c0 * left[i, 1] - c1 * left[i, 0]
            norm = np.maximum(np.sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]), 1e-12)
            for k in range(3):
                up[k] /= norm
            row = i * (n - 1) + j
            ra = np.maximum(need[i, j], 0.0)
            rb = np.maximum(need[i, j + 1], 0.0)
            for k in range(3):
                seg_a[row, k] = pts[i, j, k]
                seg_b[row, k] = pts[i, j + 1, k]
            for q in range(8):
                ring_row = m + q * m + row
                for k in range(3):
                    off = ring[0, q] * left[i, k] + ring[1, q] * up[k]
                    seg_a[ring_row, k] = off * ra + pts[i, j, k]
                    seg_b[ring_row, k] = off * rb + pts[i, j + 1, k]
    for h in range(H):
        for e in range(E):
            row = 9 * m + h * E + e
            for k in range(3):
                seg_a[row, k] = ends[h, k]
                seg_b[row, k] = ends[h, k] + reach[e, k]
    return pts, need, seg_a, seg_b


def _failed_at_roof(cave: CaveLike, hits, slack, sp):
    """For failed arcs: is the first failure on rock above the robot? On the first chord hit:
    yes if only ring chords above the centre chord met rock (the obstacle is above the
    robot). With no chord hit, at the worst clearance sample: yes if nearer the roof than the
    floor. ``hits`` (9, R, n-1): the centre chords' occlusion, then their rings'."""
    ring_hit = hits[1:]
    chord_hit = hits[0] | ring_hit.any(axis=0)
    R = len(chord_hit)
    out = np.zeros(R, dtype=bool)
    has_hit = chord_hit.any(axis=1)
    first = np.argmax(chord_hit, axis=1)
    h = ring_hit[:, np.arange(R), first].T  # (R, 8): the ring of the first hit chord
    above = (h & _RING_UP).any(axis=1) & ~(h & _RING_DOWN).any(axis=1)
    out[has_hit] = above[has_hit]
    only_pt = (~has_hit).nonzero()[0]
    if only_pt.size and slack.shape[1]:
        sl = slack[only_pt]
        worst = np.argmin(np.where(np.isnan(sl), -np.inf, sl), axis=1)
        p = sp[only_pt, worst]
        roof = np.asarray(cave.ceiling_z(p[:, :2]), dtype=float)
        floor = np.asarray(cave.floor_z(p[:, :2]), dtype=float)
        out[only_pt] = (roof - p[:, 2]) < (p[:, 2] - floor)
    return out
