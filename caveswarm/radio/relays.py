"""Relay-chain planning: where robots must stand so every passage has a radio path to Base 0.

The paper's eq. 7 counts the robots a straight tube of length d needs at 30 m range:
N = ceil(d / 30) + 2 (Base 0 on top of the entrance, Base 1 at its foot, relays every 30 m and the
last one at the end of the passage). `plan_relays` builds the chain in a real cave instead: from
Base 1 it walks along each passage's floor centreline (robots stand on the real floor, boulders
included) and places the next relay at the farthest point ahead that the current one reaches
(within range and in line of sight), until a relay stands at the passage's end. On a straight
tube that is the formula exactly; bends, meanders and boulders cut sight lines short and need
more robots. An entrance shaft deeper than the range gets relays of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.radio.links import PAPER_RANGE_M

# Relative slack on the range test, so that relays spaced exactly `range_m` apart (the
# straight-tube case) are not rejected for a rounding error of 1e-14 m.
RANGE_RTOL = 1e-9
# A relay whose sight line is limited by a wall stands this far (along the path) short of the last
# visible point, so the link is not a grazing ray.
LOS_MARGIN_M = 0.25
# Bisection on line of sight: points per pass and passes (resolution: sample gap / 32^4).
_BISECT_POINTS = 33
_BISECT_PASSES = 4


def eq7_robots(length_m: float, range_m: float = PAPER_RANGE_M) -> int:
    """The paper's eq. 7, rounded up: ceil(d / range) + 2 robots for a straight tube of d m.

    11, 19, 36, 69 for d = 250, 500, 1000, 2000 m at 30 m range.
    """
    return int(math.ceil(length_m / range_m - RANGE_RTOL)) + 2


@dataclass(frozen=True)
class RelayPlan:
    """Relay positions for a cave (relays only; the two bases are not in the arrays).

    positions_m (K, 3); passage (K,) int and station_m (K,) along it; links_to (K,) int: the relay
    each one hears from (its predecessor in the chain), -1 for Base 1, -2 for Base 0 (shaft
    relays). shaft_relays: how many of the K stand in the entrance shaft because Base 0 and Base 1
    are out of range or sight of each other (0 in the paper's geometry).
    """

    positions_m: np.ndarray
    passage: np.ndarray
    station_m: np.ndarray
    links_to: np.ndarray
    shaft_relays: int
    range_m: float
    main_length_m: float
    complete: bool = True

    @property
    def n_relays(self) -> int:
        return int(self.positions_m.shape[0])

    @property
    def n_robots(self) -> int:
        """Robots the plan needs, the two bases included (the count eq. 7 predicts)."""
        return self.n_relays + 2

    @property
    def eq7(self) -> int:
        return eq7_robots(self.main_length_m, self.range_m)

    def hop_lengths_m(self, base1_m: np.ndarray, base0_m: np.ndarray) -> np.ndarray:
        """Distance from each relay to the node it hears from (K,)."""
        pts = np.vstack([self.positions_m, base1_m[None], base0_m[None]])
        prev = np.where(self.links_to >= 0, self.links_to, self.n_relays - 1 - self.links_to)
        return np.linalg.norm(self.positions_m - pts[prev], axis=1)


def _passage_path(cave: object, p: int, height_m: float) -> tuple[np.ndarray, ...]:
    """Samples from the skylight (station 0 of the main tube) to the end of passage p.

    Returns points (K, 3) at robot height over the floor, their arc length (K,), and the passage
    and station of each sample.
    """
    chain = []
    q: int | None = p
    while q is not None:
        chain.append(q)
        q = cave.passages[q].parent
    chain.reverse()
    pts, pas, sta = [], [], []
    for k, q in enumerate(chain):
        ps = cave.passages[q]
        s = np.asarray(ps.station_m, np.float64)
        keep = s >= 0.0 if k == 0 else np.ones(s.shape[0], bool)
        if k + 1 < len(chain):
            # parent passage: only up to the junction of the next passage in the chain
            keep &= s <= cave.passages[chain[k + 1]].junction_station_m
        pts.append(np.asarray(ps.floor, np.float64)[keep])
        pas.append(np.full(int(keep.sum()), q))
        sta.append(s[keep])
    points = np.vstack(pts)
    if hasattr(cave, "floor_z"):
        # stand on the real floor (roughness and boulders), not on the nominal one: a point
        # 0.15 m over the nominal floor can be inside a bump, and would see nothing
        z = np.asarray(cave.floor_z(points[:, :2]), np.float64)
        points[:, 2] = np.where(np.isfinite(z), z, points[:, 2])
    points = points + np.array([0.0, 0.0, height_m])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return points, arc, np.concatenate(pas), np.concatenate(sta)


def _interp(points: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(s, arc, points[:, k]) for k in range(3)])


def _reach_ok(cave: object, cur: np.ndarray, pts: np.ndarray, range_m: float) -> np.ndarray:
    """In range of `cur`, and in sight both ways (a grazing ray may differ by direction)."""
    d = np.linalg.norm(pts - cur, axis=1)
    ok = d <= range_m * (1.0 + RANGE_RTOL)
    if ok.any():
        tgt = pts[ok]
        src = np.broadcast_to(cur, tgt.shape)
        both = np.vstack([src, tgt]), np.vstack([tgt, src])
        blocked = np.asarray(cave.occluded(*both), bool).reshape(2, -1).any(axis=0)
        ok[ok] = ~blocked
    return ok


def _first_false(ok: np.ndarray) -> int:
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else -1


def _next_relay(
    cave: Any,
    points: np.ndarray,
    arc: np.ndarray,
    cur: np.ndarray,
    cur_s: float,
    range_m: float,
) -> float | None:
    """Arc length of the next relay from a relay at `cur` (arc `cur_s`); None: end reached.

    The next relay goes to the farthest point of the path ahead that `cur` reaches (in range and
    in sight). Looking past the first hidden point matters: a relay on a boulder's crest cannot
    see the floor just behind it, but sees well beyond.
    """
    i0 = int(np.searchsorted(arc, cur_s, side="right"))
    # chord <= arc, and meanders bend at most 75 deg: no sample beyond 3 ranges is in range
    i1 = int(np.searchsorted(arc, cur_s + 3.0 * range_m, side="right"))
    ok = _reach_ok(cave, cur, points[i0:i1], range_m)
    good = np.flatnonzero(ok)
    if good.size and i0 + good[-1] == arc.size - 1:
        return None  # the end of the passage is in reach: the caller puts a relay there
    g = i0 + good[-1] if good.size else i0 - 1
    lo = arc[g] if g >= i0 else cur_s
    a = points[g] if g >= i0 else cur
    hi, b = arc[g + 1], points[g + 1]
    if np.linalg.norm(b - cur) > range_m * (1.0 + RANGE_RTOL):
        # exact crossing of the range sphere on this straight piece of path
        ab, ac = b - a, a - cur
        qa, qb, qc = ab @ ab, ac @ ab, ac @ ac - range_m**2
        t = (-qb + math.sqrt(max(qb * qb - qa * qc, 0.0))) / qa if qa > 0 else 0.0
        s_star = lo + min(max(t, 0.0), 1.0) * (hi - lo)
        if _reach_ok(cave, cur, _interp(points, arc, np.array([s_star])), range_m)[0]:
            return float(s_star)
        hi = s_star
    # line of sight is lost between lo and hi: bisect to the last visible point, then step back
    # LOS_MARGIN_M so that the sight line does not graze the wall (a grazing ray is decided by
    # float32 rounding in embree, and may be blocked for the next query)
    for _ in range(_BISECT_PASSES):
        s = np.linspace(lo, hi, _BISECT_POINTS)
        okb = _reach_ok(cave, cur, _interp(points, arc, s), range_m)
        f = _first_false(okb)
        if f < 0:
            lo = s[-1]
            break
        if f == 0:
            break
        lo, hi = s[f - 1], s[f]
    back = max(lo - LOS_MARGIN_M, 0.5 * (cur_s + lo))
    if _reach_ok(cave, cur, _interp(points, arc, np.array([back])), range_m)[0]:
        return float(back)
    return float(lo)


def _chain(
    cave: Any,
    points: np.ndarray,
    arc: np.ndarray,
    start: np.ndarray,
    range_m: float,
    start_s: float = 0.0,
) -> tuple[list[float], bool]:
    """Greedy chain along one path from a node at arc `start_s`.

    Returns the arc lengths of the relays placed after the start, and whether the chain reached
    the end of the path.
    """
    out: list[float] = []
    cur, cur_s = start, start_s
    end = float(arc[-1])
    while True:
        s = _next_relay(cave, points, arc, cur, cur_s, range_m)
        if s is None:
            if end - cur_s > 1e-9 or (not out and start_s == 0.0):
                out.append(end)
            return out, True
        if s <= cur_s + 1e-6:
            return out, False  # no progress: the path leaves sight within a micrometre
        out.append(s)
        cur, cur_s = _interp(points, arc, np.array([s]))[0], s


def _shared_start(parent_arcs: list[float], shared_end_arc: float, range_m: float) -> int:
    """How many of the parent's relays a branch path shares (0: start again from Base 1).

    `_next_relay` looks at samples up to 3 ranges ahead (and one more): while that window lies
    within the samples both paths share, the branch's greedy chain makes the parent's choices.
    """
    k = 0  # decisions from Base 1 (arc 0), then from each parent relay in turn
    node_arc = 0.0
    while node_arc + 3.0 * range_m < shared_end_arc and k < len(parent_arcs):
        node_arc = parent_arcs[k]
        k += 1
    return k


def _shaft_relays(cave: Any, base1: np.ndarray, base0: np.ndarray, range_m: float) -> np.ndarray:
    """Relays on the straight line from Base 1 up to Base 0 when they cannot hear each other."""
    d = float(np.linalg.norm(base0 - base1))
    if d <= range_m * (1.0 + RANGE_RTOL) and not cave.occluded(base1[None], base0[None])[0]:
        return np.zeros((0, 3))
    k = max(int(math.ceil(d / range_m - RANGE_RTOL)) - 1, 1)
    t = np.arange(1, k + 1) / (k + 1)
    pts = base1 + t[:, None] * (base0 - base1)
    seq = np.vstack([base1, pts, base0])
    if cave.occluded(seq[:-1], seq[1:]).any():
        # go up the shaft axis first, then across to Base 0
        top = np.array([base1[0], base1[1], base0[2]])
        legs = [(base1, top), (top, base0)]
        out = []
        for a, b in legs:
            n = max(int(math.ceil(np.linalg.norm(b - a) / range_m - RANGE_RTOL)), 1)
            out.append(a + (np.arange(1, n + 1) / n)[:, None] * (b - a))
        pts = np.vstack(out)[:-1]
    return pts


# A range below a few robot diameters places relays that touch; above 100 km no cave has a
# line of sight that long. Both bounds keep the chain's length (and memory) finite.
MIN_RANGE_M = 1.0
MAX_RANGE_M = 100_000.0
RANGE_ALLOWED = f"must be a radio range in [{MIN_RANGE_M:g}, {MAX_RANGE_M:g}] m"


def plan_relays(
    cave: object,
    range_m: float = PAPER_RANGE_M,
    height_m: float | None = None,
) -> RelayPlan:
    """Relay chain from Base 1 along every passage of `cave` (see the module docstring).

    range_m: radio range (the paper's 30 m). height_m: antenna height over the floor, by default
    the robot radius (a robot resting on the floor, its antenna at its centre). Branches start
    from the chain of their parent: relays shared with it are counted once.
    """
    if not (isinstance(range_m, int | float) and MIN_RANGE_M <= range_m <= MAX_RANGE_M):
        raise ConfigError("relays.range_m", range_m, RANGE_ALLOWED)
    if height_m is None:
        height_m = float(getattr(getattr(cave, "spec", None), "robot_radius_m", 0.15))
    base1 = np.asarray(cave.base1, np.float64)
    base0 = np.asarray(cave.base0, np.float64)
    shaft = _shaft_relays(cave, base1, base0, range_m)
    positions = [p for p in shaft]
    passage = [-1] * len(positions)
    station = [float("nan")] * len(positions)
    links_to = [-2] + list(range(len(positions) - 1))
    links_to = links_to[: len(positions)]
    # shaft relays are listed from the top (Base 0) down, each hearing the one above
    if len(positions):
        positions = positions[::-1]
    complete = True
    seen: dict[tuple, int] = {}
    # per passage: arc lengths (along its path from Base 1) and plan indices of its chain
    chains: dict[int, tuple[list[float], list[int]]] = {}
    for p in range(len(cave.passages)):
        points, arc, pas, sta = _passage_path(cave, p, height_m)
        parent = cave.passages[p].parent
        shared_arcs: list[float] = []
        shared_idx: list[int] = []
        if parent is not None and parent in chains:
            # the samples before this passage's own are its parent's path, arc for arc
            n_shared = int(np.count_nonzero(pas != p))
            k = _shared_start(chains[parent][0], float(arc[max(n_shared - 1, 0)]), range_m)
            shared_arcs, shared_idx = chains[parent][0][:k], chains[parent][1][:k]
        if shared_arcs:
            start_s = shared_arcs[-1]
            start = _interp(points, arc, np.array([start_s]))[0]
            prev = shared_idx[-1]
        else:
            start_s, start, prev = 0.0, base1, -1
        arcs, done = _chain(cave, points, arc, start, range_m, start_s)
        complete &= done
        own_arcs, own_idx = list(shared_arcs), list(shared_idx)
        for s in arcs:
            pos = _interp(points, arc, np.array([s]))[0]
            key = tuple(np.round(pos, 6))
            if key in seen:
                prev = seen[key]
            else:
                i = int(np.clip(np.searchsorted(arc, s, side="right") - 1, 0, arc.size - 1))
                j = min(i + 1, arc.size - 1)
                w = 0.0 if j == i else (s - arc[i]) / (arc[j] - arc[i])
                q = int(pas[j] if w > 0 else pas[i])
                st = float(sta[i] + w * (sta[j] - sta[i])) if pas[i] == pas[j] else float(sta[j])
                positions.append(pos)
                passage.append(q)
                station.append(st)
                links_to.append(prev)
                prev = len(positions) - 1
                seen[key] = prev
            own_arcs.append(s)
            own_idx.append(prev)
        chains[p] = (own_arcs, own_idx)
    main_len = float(
        getattr(getattr(cave, "spec", None), "length_m", cave.passages[0].station_m[-1])
    )
    return RelayPlan(
        positions_m=np.array(positions).reshape(-1, 3),
        passage=np.array(passage, np.int64),
        station_m=np.array(station),
        links_to=np.array(links_to, np.int64),
        shaft_relays=int(shaft.shape[0]),
        range_m=float(range_m),
        main_length_m=main_len,
        complete=bool(complete),
    )
