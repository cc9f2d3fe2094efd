"""Radio link models: which node pairs can talk, how reliably, and how fast.

A link model is a function ``model(positions_m (N, 3), cave) -> Links``. ``cave`` is anything
with ``occluded(a (M, 3), b (M, 3)) -> bool (M,)`` (a `caveswarm.cave.Cave`, or a test double).
Candidate pairs are those within the model's maximum range: for a team (up to
`_BRUTE_FORCE_NODES` nodes) a compiled test of every pair, for larger graphs
``scipy.spatial.cKDTree.query_pairs`` (both give the same pairs, sorted by (i, j)); then one
batched occlusion query decides line of sight for all of them.

Two models are provided:

- `disk_los` (the paper's, the default): linked when within 30 m and in line of sight; every link
  has quality 1 and the same bit rate.
- `log_distance`: received power from a log-distance path-loss law (separate exponents for line of
  sight and blocked paths, or a per-corner increase of the exponent as in DARPA SubT's virtual
  comms model), optional seeded log-normal shadowing, a noise floor, packet loss from SNR (QPSK)
  and a bit-rate cap.

Every default is documented in `docs/model/radio.md` with its source.
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit
from scipy.spatial import cKDTree
from scipy.special import erfc

from caveswarm.errors import ConfigError

# The paper: "2.4 GHz S-band, 30 m range, every robot can relay".
PAPER_RANGE_M = 30.0
# The paper gives no data rate. DARPA SubT's virtual comms model caps every link at 1 Mbit/s
# (radio_config/capacity = 1000000 in its world files); we use the same cap.
DEFAULT_RATE_BPS = 1.0e6


class Occluder(Protocol):
    """Anything that answers line-of-sight queries: a `Cave`, or a test double."""

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Links:
    """The links among `n_nodes` nodes at one instant (structure of arrays, one row per link).

    pairs      (M, 2) int64, i < j, sorted lexicographically; links are symmetric.
    dist_m     (M,) float64, straight-line distance.
    los        (M,) bool, the segment between the two nodes is clear of the cave.
    quality    (M,) float64 in (0, 1], packet delivery ratio of one packet (1 for `disk_los`).
    rate_bps   (M,) float64, raw bit rate; the goodput of a link is ``rate_bps * quality``
               (losses are repaired by retransmission, see `network.Transport`).
    snr_db     (M,) float64 signal-to-noise ratio (inf for `disk_los`).
    """

    n_nodes: int
    pairs: np.ndarray
    dist_m: np.ndarray
    los: np.ndarray
    quality: np.ndarray
    rate_bps: np.ndarray
    snr_db: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_links(self) -> int:
        return int(self.pairs.shape[0])

    @property
    def goodput_bps(self) -> np.ndarray:
        """Useful bits per second after retransmissions (M,)."""
        return self.rate_bps * self.quality

    def degree(self) -> np.ndarray:
        """Number of links of each node (N,)."""
        return np.bincount(self.pairs.ravel(), minlength=self.n_nodes)


LinkModel = Callable[[np.ndarray, Occluder], Links]


def _check_positions(positions_m: np.ndarray) -> np.ndarray:
    pos = np.asarray(positions_m, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ConfigError("radio.positions_m", getattr(pos, "shape", pos), "must have shape (N, 3)")
    # np.count_nonzero: a direct C call (np.all's Python wrapper costs more than the test)
    if np.count_nonzero(np.isfinite(pos)) < pos.size:
        raise ConfigError("radio.positions_m", "non-finite", "all coordinates must be finite")
    return pos


def candidate_pairs(
    positions_m: np.ndarray, max_range_m: float, alive: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (M, 2) with i < j closer than `max_range_m`, and their distances (M,).

    Pairs involving a node with ``alive == False`` are left out. Sorted by (i, j) so that the
    output, and any random draws made per pair, do not depend on the KD-tree's internal order.
    """
    pos = _check_positions(positions_m)
    keys = _pair_keys(pos, max_range_m, alive)
    if keys.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0)
    pairs = _split(keys, pos.shape[0])
    return pairs, _distances(pos[pairs[:, 0]], pos[pairs[:, 1]])


def _pair_keys(pos: np.ndarray, max_range_m: float, alive: np.ndarray | None) -> np.ndarray:
    """Keys i * n + j (i < j), sorted, of the pairs of alive nodes closer than `max_range_m`."""
    n = pos.shape[0]
    live = np.ones(n, bool) if alive is None else np.asarray(alive, dtype=bool)
    if live.shape != (n,):
        raise ConfigError("radio.alive", live.shape, f"must have shape ({n},), one per node")
    if n <= _BRUTE_FORCE_NODES:  # a team: every pair is cheaper than building a tree
        return _close_pair_keys(pos, live, max_range_m * max_range_m)
    idx = None  # None: every node takes part, a tree index is a node index
    if np.count_nonzero(live) < n:
        idx = np.flatnonzero(live)
    sub = pos if idx is None else pos[idx]
    if sub.shape[0] < 2:
        return np.zeros(0, np.int64)
    pairs = cKDTree(sub).query_pairs(max_range_m, output_type="ndarray")
    pairs = pairs.astype(np.int64, copy=False)
    if pairs.size == 0:
        return np.zeros(0, np.int64)
    if idx is not None:
        pairs = idx[pairs]
    # query_pairs gives i < j; idx is increasing, so that survives the mapping. Sort on one
    # integer key (np.lexsort on two columns is 40 times slower at 30k pairs).
    return np.sort(pairs[:, 0] * n + pairs[:, 1])


# Up to this many nodes, pairs come from a compiled test of every pair (a few microseconds
# for a team of 40, where building and querying a KD-tree costs some 40 us); above, the tree.
_BRUTE_FORCE_NODES = 256


@njit(cache=True, nogil=True, error_model="numpy")
def _close_pair_keys(pos: np.ndarray, live: np.ndarray, r2: float) -> np.ndarray:
    """Keys i * n + j (i < j, both live), in increasing order, of the pairs whose squared
    distance ((dx^2 + dy^2) + dz^2, the KD-tree's own sum) is at most r2: the pairs
    `cKDTree.query_pairs` finds."""
    n = pos.shape[0]
    out = np.empty(n * (n - 1) // 2, np.int64)
    m = 0
    for i in range(n):
        if not live[i]:
            continue
        for j in range(i + 1, n):
            if live[j]:
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                dz = pos[i, 2] - pos[j, 2]
                if dx * dx + dy * dy + dz * dz <= r2:
                    out[m] = i * n + j
                    m += 1
    return out[:m]


def _split(keys: np.ndarray, n: int) -> np.ndarray:
    """Pairs (M, 2) [i, j] of keys i * n + j (one divmod straight into the columns)."""
    pairs = np.empty((keys.shape[0], 2), np.int64)
    np.divmod(keys, n, out=(pairs[:, 0], pairs[:, 1]))
    return pairs


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|b - a| per row (m)."""
    return np.linalg.norm(b - a, axis=1)


def _measure(
    pos: np.ndarray, i: np.ndarray, j: np.ndarray, cave: Occluder | None
) -> tuple[np.ndarray, np.ndarray]:
    """Distance (M,) and blocked line of sight (M,) of the pairs (i, j); ``cave=None``: open."""
    a, b = pos[i], pos[j]
    if cave is None:
        return _distances(a, b), np.zeros(i.shape[0], bool)
    return _distances(a, b), np.asarray(cave.occluded(a, b), dtype=bool)


def _measured_pairs(
    positions_m: np.ndarray, max_range_m: float, alive: np.ndarray | None,
    cave: Occluder | None, los_cache: LosCache | None,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """Checked positions, and the pairs of alive nodes within range with their distances and
    blocked line of sight (None: no pair), through `los_cache` if given."""
    pos = _check_positions(positions_m)
    keys = _pair_keys(pos, max_range_m, alive)
    if keys.size == 0:
        return pos, None
    pairs = _split(keys, pos.shape[0])
    i, j = pairs[:, 0], pairs[:, 1]
    if los_cache is None:
        dist, blocked = _measure(pos, i, j, cave)
    else:
        dist, blocked = los_cache.measure(pos, keys, i, j, cave)
    return pos, (pairs, dist, blocked)


class LosCache:
    """The distances and line-of-sight answers of the latest link-model call, so that the next
    call asks the cave only about the pairs with an end point that moved.

    Both depend on the two end points' positions and the cave alone (the cave's mesh never
    changes), so an answer is reused only for a pair listed last time whose two positions are
    the same bytes now, asked of the same cave; every batch element of an occlusion query is
    answered on its own (one ray each), so the answers are bit for bit those of a fresh query.
    It keeps the latest call's pairs only (at most one entry per node pair), as plain arrays
    and a weak reference to the cave, which `copy.deepcopy` shares rather than copies (a deep
    copy of a World gets its own arrays and still recognises the cave if the copy shares it).
    """

    def __init__(self) -> None:
        self._cave: Callable[[], object] | None = None  # weak reference; None: nothing known
        self._pos = np.zeros((0, 3))  # positions of the latest call
        self._keys = np.zeros(0, np.int64)  # its pairs, i * n + j, sorted
        self._dist = np.zeros(0)
        self._blocked = np.zeros(0, bool)

    def measure(
        self, pos: np.ndarray, keys: np.ndarray, i: np.ndarray, j: np.ndarray, cave: Occluder | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """`_measure` of the pairs (i, j) (keys i * n + j, sorted), reusing what is known."""
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        at, known = self._lookup(pos, keys, i, j, cave)
        if np.count_nonzero(known):
            dist, blocked = self._dist[at], self._blocked[at]
            fresh = (~known).nonzero()[0]
            if fresh.size:
                dist[fresh], blocked[fresh] = _measure(pos, i[fresh], j[fresh], cave)
        else:
            dist, blocked = _measure(pos, i, j, cave)
        self._cave = _weak(cave)
        self._pos, self._keys, self._dist, self._blocked = pos.copy(), keys, dist, blocked
        # the caller may keep (and even change) what it is given: the stored arrays stay apart
        return dist.copy(), blocked.copy()

    def _lookup(
        self, pos: np.ndarray, keys: np.ndarray, i: np.ndarray, j: np.ndarray, cave: Occluder | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Where each pair sits in the stored arrays, and whether its stored answer holds."""
        old = self._keys
        same_cave = self._cave is not None and self._cave() is (_OPEN if cave is None else cave)
        if not same_cave or pos.shape != self._pos.shape or old.size == 0:
            return np.zeros(keys.size, np.int64), np.zeros(keys.size, bool)
        # exact bytes: -0.0 and 0.0 count as a move
        moved = (pos.view(np.int64) != self._pos.view(np.int64)).any(axis=1)
        at = np.searchsorted(old, keys)
        at[at == old.size] = 0
        known = old[at] == keys
        known &= ~moved[i]
        known &= ~moved[j]
        return at, known


class _Open:
    """Stands for ``cave=None`` (open space) in a `LosCache`."""


_OPEN = _Open()


def _weak(cave: Occluder | None) -> Callable[[], object] | None:
    """A weak reference to the cave (None for one that cannot be weakly referenced: not cached)."""
    try:
        return weakref.ref(_OPEN if cave is None else cave)
    except TypeError:
        return None


def _empty_links(n: int) -> Links:
    z = np.zeros(0)
    return Links(n, np.zeros((0, 2), np.int64), z, np.zeros(0, bool), z, z, z)


def disk_los(
    positions_m: np.ndarray,
    cave: Occluder | None,
    *,
    range_m: float = PAPER_RANGE_M,
    rate_bps: float = DEFAULT_RATE_BPS,
    alive: np.ndarray | None = None,
    los_cache: LosCache | None = None,
) -> Links:
    """The paper's radio: a link wherever two nodes are within `range_m` and in line of sight.

    Range 30 m is the paper's (SphereX, 2.4 GHz S-band); the paper gives no bit rate, so
    `rate_bps` defaults to DARPA SubT's 1 Mbit/s cap. ``cave=None`` means open space (no
    occlusion). Nodes with ``alive == False`` have no links. Every link has quality 1.
    ``los_cache``: reuse the line of sight of pairs that did not move since its last call (the
    same links as without it, computed faster when few nodes move between calls).
    """
    if not (isinstance(range_m, int | float) and math.isfinite(range_m) and range_m > 0):
        raise ConfigError("radio.range_m", range_m, "must be a positive finite number of metres")
    if not (isinstance(rate_bps, int | float) and math.isfinite(rate_bps) and rate_bps > 0):
        raise ConfigError("radio.rate_bps", rate_bps, "must be a positive finite bit rate")
    pos, found = _measured_pairs(positions_m, range_m, alive, cave, los_cache)
    n = pos.shape[0]
    if found is None:
        return _empty_links(n)
    pairs, dist, blocked = found
    if np.count_nonzero(blocked):
        keep = (~blocked).nonzero()[0]
        pairs, dist = pairs[keep], dist[keep]
    m = pairs.shape[0]
    return Links(
        n_nodes=n,
        pairs=pairs,
        dist_m=dist,
        los=np.ones(m, bool),
        quality=np.ones(m),
        rate_bps=np.full(m, float(rate_bps)),
        snr_db=np.full(m, np.inf),
    )


@dataclass(frozen=True)
class LogDistanceParams:
    """Parameters of `log_distance`; defaults and sources in docs/model/radio.md.

    Received power (dBm): P_rx = tx_power_dbm - l0_db - 10 n log10(d / 1 m) + X, X ~ N(0, sigma).
    ``nlos="exponent"``: n = n_los in line of sight, n_nlos when blocked.
    ``nlos="corners"`` (the DARPA SubT visibility model's form): for every pair
    n = n_los + corner_exponent * min(corners, max_corners), corners counted from the turning of
    the cave centreline between the two nodes (a blocked pair counts at least one).
    """

    tx_power_dbm: float = 20.0  # SubT radio_config/tx_power
    l0_db: float = 40.0  # SubT range_config/L0: loss at 1 m (free space at 2.4 GHz: 40.0 dB)
    n_los: float = 2.5  # SubT range_config/fading_exponent
    n_nlos: float = 4.5  # SubT: 2.5 + 0.2 per unit visibility cost, saturated at cost 10
    nlos: str = "exponent"  # "exponent" | "corners"
    corner_exponent: float = 0.4  # per 90 deg corner; assumption (see radio.md)
    corner_angle_rad: float = math.pi / 2.0
    max_corners: float = 5.0  # 5 x 0.4 = SubT's saturated +2.0
    sigma_db: float = 10.0  # SubT range_config/sigma (applied only when an rng is given)
    noise_floor_dbm: float = -90.0  # SubT radio_config/noise_floor
    packet_bytes: int = 1024  # assumption: a 1 KiB radio frame
    min_quality: float = 0.1  # below this delivery ratio a link is not listed (assumption)
    max_range_m: float = PAPER_RANGE_M  # hard cut-off, like SubT's max_range (500 m there)
    capacity_bps: float = DEFAULT_RATE_BPS  # SubT radio_config/capacity

    def __post_init__(self) -> None:
        if self.nlos not in ("exponent", "corners"):
            raise ConfigError("radio.nlos", self.nlos, "must be 'exponent' or 'corners'")
        for name in ("max_range_m", "capacity_bps", "corner_angle_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"radio.{name}", v, "must be a positive finite number")
        for name in ("n_los", "n_nlos", "corner_exponent", "max_corners", "sigma_db"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"radio.{name}", v, "must be a finite number >= 0")
        if not (0.0 < self.min_quality <= 1.0):
            raise ConfigError("radio.min_quality", self.min_quality, "must be in (0, 1]")
        if not (isinstance(self.packet_bytes, int) and self.packet_bytes > 0):
            raise ConfigError("radio.packet_bytes", self.packet_bytes, "must be a positive integer")


def received_power_dbm(
    dist_m: np.ndarray, exponent: np.ndarray | float, p: LogDistanceParams
) -> np.ndarray:
    """Mean received power (dBm) at `dist_m` for path-loss `exponent` (no shadowing).

    Distances under 1 m (the reference distance of L0) are clamped to 1 m.
    """
    d = np.maximum(np.asarray(dist_m, np.float64), 1.0)
    return p.tx_power_dbm - p.l0_db - 10.0 * np.asarray(exponent) * np.log10(d)


def packet_delivery_ratio(snr_db: np.ndarray, packet_bytes: int) -> np.ndarray:
    """Probability that a packet of `packet_bytes` arrives intact, for QPSK at `snr_db`.

    BER = erfc(sqrt(SNR)) as in SubT's ``QPSKPowerToBER``; PDR = (1 - BER)^(8 packet_bytes).
    (SubT raises (1 - BER) to the number of bytes; bits is the physical count.)
    """
    snr = np.power(10.0, np.asarray(snr_db, np.float64) / 10.0)
    ber = np.minimum(erfc(np.sqrt(snr)), 1.0)
    # log1p keeps precision when BER is tiny (the usual case)
    with np.errstate(divide="ignore"):
        return np.exp(8.0 * packet_bytes * np.log1p(-np.minimum(ber, 1.0 - 1e-16)))


def corner_count(cave: object, a_m: np.ndarray, b_m: np.ndarray, angle_rad: float) -> np.ndarray:
    """Corners between a and b: centreline turning between their stations / `angle_rad`.

    Uses ``cave.locate`` and ``cave.passages`` (tangents). Points in different passages add
    the turning of each to its junction plus one corner for the junction itself.
    """
    sa, _, pa = cave.locate(a_m)
    sb, _, pb = cave.locate(b_m)
    turn = [_cumulative_turn(p) for p in cave.passages]

    def along(passage: np.ndarray, station: np.ndarray) -> np.ndarray:
        out = np.zeros(station.shape[0])
        for k, (st, cum) in enumerate(turn):
            m = passage == k
            if m.any():
                out[m] = np.interp(station[m], st, cum)
        return out

    ta, tb = along(pa, sa), along(pb, sb)
    same = pa == pb
    total = np.where(same, np.abs(ta - tb), ta + tb)
    return np.floor(total / angle_rad + 0.5) + np.where(same, 0.0, 1.0)


def _cumulative_turn(passage: object) -> tuple[np.ndarray, np.ndarray]:
    """Stations of a passage and the total absolute heading change up to each (rad)."""
    tg = np.asarray(passage.tangent, np.float64)
    heading = np.unwrap(np.arctan2(tg[:, 1], tg[:, 0]))
    cum = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(heading)))])
    return np.asarray(passage.station_m, np.float64), cum


def log_distance(
    positions_m: np.ndarray,
    cave: Occluder | None,
    *,
    params: LogDistanceParams | None = None,
    rng: np.random.Generator | None = None,
    alive: np.ndarray | None = None,
    los_cache: LosCache | None = None,
) -> Links:
    """Log-distance path loss with LOS/NLOS exponents, shadowing, noise floor and PER.

    Shadowing N(0, sigma_db) is drawn per link, in (i, j) order, from `rng` only when an rng is
    given (never from global random state): without it the model is deterministic. A pair is
    listed when within ``max_range_m`` and its packet delivery ratio is at least
    ``min_quality``. ``rate_bps`` is the capacity cap; the link's goodput is rate x quality.
    ``los_cache`` as for `disk_los`.
    """
    p = params if params is not None else LogDistanceParams()
    pos, found = _measured_pairs(positions_m, p.max_range_m, alive, cave, los_cache)
    n = pos.shape[0]
    if found is None:
        return _empty_links(n)
    pairs, dist, blocked = found
    i, j = pairs[:, 0], pairs[:, 1]
    los = ~blocked
    if p.nlos == "exponent":
        exponent = np.where(los, p.n_los, p.n_nlos)
    else:
        if cave is None or not hasattr(cave, "locate"):
            raise ConfigError("radio.nlos", "corners", "needs a cave with locate() and passages")
        corners = corner_count(cave, pos[i], pos[j], p.corner_angle_rad)
        # a blocked path with no centreline turning (a boulder, a rise) still costs one corner
        corners = np.where(los, corners, np.maximum(corners, 1.0))
        exponent = p.n_los + p.corner_exponent * np.minimum(corners, p.max_corners)
    rx = received_power_dbm(dist, exponent, p)
    if rng is not None and p.sigma_db > 0:
        rx = rx + rng.normal(0.0, p.sigma_db, size=rx.shape[0])
    snr = rx - p.noise_floor_dbm
    q = packet_delivery_ratio(snr, p.packet_bytes)
    keep = q >= p.min_quality
    m = int(keep.sum())
    return Links(
        n_nodes=n,
        pairs=pairs[keep],
        dist_m=dist[keep],
        los=los[keep],
        quality=q[keep],
        rate_bps=np.full(m, float(p.capacity_bps)),
        snr_db=snr[keep],
    )


LINK_MODELS: dict[str, Callable[..., Links]] = {"disk_los": disk_los, "log_distance": log_distance}


def make_link_model(name: str = "disk_los", **params: object) -> LinkModel:
    """A configured link model ``f(positions_m, cave) -> Links`` by name.

    ``make_link_model("disk_los", range_m=25.0)``; for ``log_distance`` pass ``params=`` a
    `LogDistanceParams` (or its fields as keywords) and ``rng=`` a `np.random.Generator`.
    """
    if name not in LINK_MODELS:
        raise ConfigError("radio.model", name, f"must be one of {', '.join(LINK_MODELS)}")
    if name == "log_distance":
        rng = params.pop("rng", None)
        lp = params.pop("params", None)
        if params:
            try:
                lp = LogDistanceParams(**params)
            except TypeError as e:
                raise ConfigError(
                    "radio", sorted(params), f"unknown log_distance field: {e}"
                ) from None
        return functools.partial(log_distance, params=lp, rng=rng)
    try:
        # check the keywords now, not at the first call
        disk_los(np.zeros((0, 3)), None, **params)
    except TypeError as e:
        raise ConfigError("radio", sorted(params), f"unknown disk_los field: {e}") from None
    return functools.partial(disk_los, **params)
