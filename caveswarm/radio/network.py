"""The relay network: link graph, routes to Base 0, weak points, and store-and-forward transport.

Fewest-hop routes come from a compiled breadth-first search (they are in the simulation's hot
path; among equal routes the next hop is the neighbour with the lowest index), the most
reliable ones from `scipy.sparse.csgraph`; `to_networkx` exports the same graph for users.
Node 0 is Base 0 unless told otherwise (``base=``).

Transport (`Transport`) is a fluid store-and-forward model over the routing tree: each node
holds messages in a bounded byte buffer; over an interval dt every tree link (child, parent)
carries at most ``floor(rate_bps * quality * dt / 8)`` bytes, shared by the traffic in both
directions, oldest data first; data may cross several hops within one interval (a relay
forwards what it has just received, within its own link's budget). Bytes are integers and
conserved exactly: generated = delivered + buffered + dropped, every drop with a reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from numba import njit
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from caveswarm.errors import ConfigError
from caveswarm.radio.links import Links
from caveswarm.radio.waves import BYTES, DST, HOLDER, interval

ROUTE_METRICS = ("hops", "quality")
# Added to each link's -ln(quality) so that, among routes of equal quality, the one with fewer
# hops wins (and so that perfect links, -ln 1 = 0, are still stored as edges).
HOP_TIEBREAK = 1e-9
# Up to this many links `adjacency` builds its CSR matrix directly (measured crossover with
# scipy's COO -> CSR conversion: about 2000 links).
_DIRECT_CSR_MAX_LINKS = 1024
# Node counts whose indices fit the int32 that scipy stores small matrices' indices in.
_INT32_NODES = 1 << 31


def adjacency(links: Links, weight: str = "hops") -> csr_matrix:
    """Symmetric (N, N) sparse matrix of the link graph.

    weight: "hops" (1 per link), "quality" (-ln(quality) + 1e-9: the shortest path is the most
    reliable one, fewest hops among ties) or "distance" (metres).
    """
    n = links.n_nodes
    if weight == "hops" and links.n_links <= _DIRECT_CSR_MAX_LINKS and n < _INT32_NODES:
        return _unit_csr(links.pairs, n)  # a team's graph: no weight array needed
    if weight == "hops":
        w = np.ones(links.n_links)
    elif weight == "quality":
        w = -np.log(links.quality) + HOP_TIEBREAK
    elif weight == "distance":
        w = np.maximum(links.dist_m, 1e-12)
    else:
        raise ConfigError("radio.route_metric", weight, "must be 'hops', 'quality' or 'distance'")
    i, j = links.pairs[:, 0], links.pairs[:, 1]
    rows, cols, data = np.concatenate([i, j]), np.concatenate([j, i]), np.concatenate([w, w])
    if links.n_links > _DIRECT_CSR_MAX_LINKS:
        return csr_matrix((data, (rows, cols)), shape=(n, n))
    # The canonical CSR (rows in order, columns sorted within a row) built directly: the same
    # matrix as the COO -> CSR conversion above, at half its cost on a team's graph (whose
    # fixed overheads it skips; its counting sort wins on large graphs). Repeated entries (a
    # pair listed twice, a self-link) are summed by that conversion, so they take it; keys
    # are unique otherwise, and any sort gives the one order.
    key = rows.astype(np.int64, copy=False) * n + cols
    order = np.argsort(key)
    key = key[order]
    if key.size > 1 and (key[1:] == key[:-1]).any():
        return csr_matrix((data, (rows, cols)), shape=(n, n))
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return csr_matrix((data[order], cols[order], indptr), shape=(n, n))


def _unit_csr(pairs: np.ndarray, n: int) -> csr_matrix:
    """`adjacency` with weight 1 on every link, for a team's graph (up to a thousand links).

    Every entry is 1, so sorting the keys (row * n + column) of both directions is all the
    ordering there is: no argsort and no gathers. The same canonical matrix as the general path.
    """
    i, j = pairs[:, 0].astype(np.int64, copy=False), pairs[:, 1].astype(np.int64, copy=False)
    key = np.concatenate([i * n + j, j * n + i])
    key.sort()
    data = np.ones(key.size)
    if key.size > 1 and np.count_nonzero(key[1:] == key[:-1]):
        # repeated entries (a pair listed twice, a self-link): scipy's conversion sums them
        return csr_matrix((data, (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))
    # int32 indices, as scipy would narrow them to anyway (after scanning them for their range)
    indptr = np.zeros(n + 1, np.int32)
    # a link adds one entry to the row of each of its two ends
    np.cumsum(np.bincount(pairs.ravel(), minlength=n), out=indptr[1:], dtype=np.int32)
    return csr_matrix((data, (key % n).astype(np.int32), indptr), shape=(n, n))


def same_graph(a: Links, b: Links) -> bool:
    """True when `a` and `b` list the same links among the same nodes (so their "hops" routes,
    which depend on nothing else, are the same)."""
    return (
        a.n_nodes == b.n_nodes
        and a.pairs.shape == b.pairs.shape
        and a.pairs.dtype == b.pairs.dtype
        and a.pairs.tobytes() == b.pairs.tobytes()
    )


@dataclass(frozen=True)
class Routes:
    """Routes from every node to the base along a shortest-path tree.

    next_hop (N,) int64: the neighbour to send to (-1 at the base and where unreachable).
    hops (N,) int64: links on the route (0 at the base, -1 unreachable).
    cost (N,) float64: route cost in the metric (hops, or -ln of end-to-end delivery ratio);
    inf where unreachable.
    """

    base: int
    metric: str
    next_hop: np.ndarray
    hops: np.ndarray
    cost: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        return self.hops >= 0

    def path(self, node: int) -> list[int]:
        """Nodes from `node` to the base, both included ([] if unreachable)."""
        if self.hops[node] < 0:
            return []
        out = [int(node)]
        while out[-1] != self.base:
            out.append(int(self.next_hop[out[-1]]))
        return out


def _tree_depth(parent: np.ndarray, root: int, reachable: np.ndarray) -> np.ndarray:
    """Depth of every node in the tree given by `parent` (-1 off the tree).

    Pointer jumping: d[v] is the number of links from v to anc[v]; each pass doubles the jump,
    so log2(depth) vectorised passes replace a walk per node.
    """
    n = parent.shape[0]
    anc = np.where(reachable, parent, np.arange(n))
    anc[root] = root
    d = reachable.astype(np.int64)
    d[root] = 0
    while (anc[reachable] != root).any():
        d = d + d[anc]
        anc = anc[anc]
    return np.where(reachable, d, -1)


def routes_to_base(
    links: Links, base: int = 0, metric: str = "hops", alive: np.ndarray | None = None
) -> Routes:
    """Routes to `base` from every node: fewest hops, or the most reliable ("quality").

    Equivalent to networkx shortest paths on the same graph (ties may pick another route of the
    same cost; with "hops" the next hop among equal routes is the neighbour with the lowest
    index, see `_fewest_hop_tree`). ``alive`` (N,) bool: a failed base makes every node
    unreachable (links should already leave failed nodes out; `disk_los(..., alive=)` does).
    """
    n = links.n_nodes
    if metric not in ROUTE_METRICS:
        raise ConfigError("radio.route_metric", metric, f"must be one of {ROUTE_METRICS}")
    if not (0 <= base < n):
        raise ConfigError("radio.base", base, f"must be a node index in [0, {n})")
    if alive is not None and not bool(np.asarray(alive)[base]):
        return Routes(
            base,
            metric,
            np.full(n, -1, np.int64),
            np.full(n, -1, np.int64),
            np.full(n, np.inf),
        )
    if metric == "hops":
        next_hop, hops = _fewest_hop_tree(_checked_pairs(links), n, base)
        return Routes(base, metric, next_hop, hops, np.where(hops >= 0, hops, np.inf))
    cost, pred = dijkstra(adjacency(links, metric), directed=True, indices=base,
                          return_predecessors=True)  # fmt: skip
    reach = np.isfinite(cost)
    next_hop = np.where(reach, pred, -1).astype(np.int64)
    next_hop[base] = -1
    hops = _tree_depth(np.where(next_hop >= 0, next_hop, 0), base, reach)
    return Routes(base, metric, next_hop, hops, cost)


def _checked_pairs(links: Links) -> np.ndarray:
    """The links' pairs (M, 2) as int64, refused unless every index is a node of the graph:
    the compiled loops that take them do not check indices."""
    pairs = np.asarray(links.pairs, np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ConfigError("radio.links.pairs", pairs.shape, "must have shape (M, 2)")
    if pairs.size and (int(pairs.min()) < 0 or int(pairs.max()) >= links.n_nodes):
        raise ConfigError("radio.links.pairs", "out of range",
                          f"node indices in [0, {links.n_nodes})")  # fmt: skip
    return pairs


@njit(cache=True, nogil=True)
def _fewest_hop_tree(pairs: np.ndarray, n: int, base: int) -> tuple[np.ndarray, np.ndarray]:
    """Breadth-first search from `base` over the links `pairs` (M, 2): the hops of every node
    to the base (-1: unreachable) and its next hop (-1 at the base and where unreachable).

    Among neighbours one hop nearer the base, the next hop is the one with the lowest index:
    a rule of our own, so routes do not depend on a library's tie-breaking (scipy's
    Dijkstra, used before, picks among equal routes by the order of its heap).
    """
    deg = np.zeros(n + 1, np.int64)
    for k in range(pairs.shape[0]):
        deg[pairs[k, 0] + 1] += 1
        deg[pairs[k, 1] + 1] += 1
    start = np.cumsum(deg)  # CSR offsets: node v's neighbours are nbr[start[v]:start[v + 1]]
    fill = start[:-1].copy()
    nbr = np.empty(start[-1], np.int64)
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        nbr[fill[a]] = b
        fill[a] += 1
        nbr[fill[b]] = a
        fill[b] += 1
    hops = np.full(n, -1, np.int64)
    next_hop = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
    hops[base] = 0
    queue[0] = base
    head, tail = 0, 1
    while head < tail:  # nodes leave the queue by depth: all of depth d before any of d + 1
        v = queue[head]
        head += 1
        for e in range(start[v], start[v + 1]):
            u = nbr[e]
            if hops[u] < 0:
                hops[u] = hops[v] + 1
                next_hop[u] = v
                queue[tail] = u
                tail += 1
            elif hops[u] == hops[v] + 1 and v < next_hop[u]:
                next_hop[u] = v
    return next_hop, hops


def components(links: Links) -> tuple[int, np.ndarray]:
    """Number of connected components and the component label of each node (N,)."""
    n, labels = connected_components(adjacency(links), directed=False)
    return int(n), labels.astype(np.int64)


def _tarjan(links: Links, roots: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Iterative Tarjan DFS: articulation mask, subtree sizes cut off, DFS tree of roots[0].

    Returns (is_articulation (N,), cut (N,), in_first_tree (N,)). cut[v] counts the nodes that
    lose their connection to the DFS root of v's tree when v is removed.
    """
    n = links.n_nodes
    g = adjacency(links)
    indptr = g.indptr.tolist()
    indices = g.indices.tolist()
    disc = [-1] * n
    low = [0] * n
    parent = [-1] * n
    size = [1] * n
    cut = [0] * n
    is_ap = [False] * n
    first_tree = [False] * n
    timer = 0
    order = list(roots) + list(range(n))
    for tree_no, r in enumerate(order):
        if disc[r] >= 0:
            continue
        disc[r] = low[r] = timer
        timer += 1
        root_children = 0
        stack = [[r, indptr[r]]]
        visited = [r]
        while stack:
            top = stack[-1]
            v, ptr = top
            if ptr < indptr[v + 1]:
                top[1] = ptr + 1
                w = indices[ptr]
                if disc[w] < 0:
                    parent[w] = v
                    disc[w] = low[w] = timer
                    timer += 1
                    stack.append([w, indptr[w]])
                    visited.append(w)
                    if v == r:
                        root_children += 1
                elif w != parent[v] and disc[w] < low[v]:
                    low[v] = disc[w]
            else:
                stack.pop()
                if stack:
                    u = parent[v]
                    if low[v] < low[u]:
                        low[u] = low[v]
                    size[u] += size[v]
                    if u != r and low[v] >= disc[u]:
                        is_ap[u] = True
                        cut[u] += size[v]
        if root_children > 1:
            is_ap[r] = True
        cut[r] = size[r] - 1
        if tree_no == 0:
            for v in visited:
                first_tree[v] = True
    return np.array(is_ap, bool), np.array(cut, np.int64), np.array(first_tree, bool)


def articulation_points(links: Links) -> np.ndarray:
    """Nodes whose removal splits their connected component (N,) bool (as networkx's)."""
    is_ap, _, _ = _tarjan(links, [])
    return is_ap


def cut_off_counts(links: Links, base: int = 0) -> np.ndarray:
    """For each node, how many other nodes would lose every route to `base` if it failed (N,).

    The paper claims a team avoids single points of failure; this makes it measurable: any
    robot with a count above 0 is one. The base's own count is its component size minus one;
    nodes not connected to the base count 0.
    """
    if not (0 <= base < links.n_nodes):
        raise ConfigError("radio.base", base, f"must be a node index in [0, {links.n_nodes})")
    _, cut, in_tree = _tarjan(links, [base])
    return np.where(in_tree, cut, 0)


def to_networkx(
    links: Links, positions_m: np.ndarray | None = None, routes: Routes | None = None
) -> nx.Graph:
    """The link graph as a `networkx.Graph` for analysis and plotting.

    Node attributes: ``pos`` (x, y, z) when positions are given, ``hops`` and ``next_hop`` when
    routes are given. Edge attributes: dist_m, los, quality, rate_bps, snr_db.
    """
    g = nx.Graph()
    for v in range(links.n_nodes):
        attrs: dict[str, object] = {}
        if positions_m is not None:
            attrs["pos"] = tuple(float(c) for c in positions_m[v])
        if routes is not None:
            attrs["hops"] = int(routes.hops[v])
            attrs["next_hop"] = int(routes.next_hop[v])
        g.add_node(v, **attrs)
    snr = links.snr_db if links.snr_db.shape[0] == links.n_links else np.full(links.n_links, np.nan)
    for k in range(links.n_links):
        g.add_edge(
            int(links.pairs[k, 0]),
            int(links.pairs[k, 1]),
            dist_m=float(links.dist_m[k]),
            los=bool(links.los[k]),
            quality=float(links.quality[k]),
            rate_bps=float(links.rate_bps[k]),
            snr_db=float(snr[k]),
        )
    return g


# --------------------------------------------------------------------------------------------
# Store-and-forward transport
#
# The transport keeps the integer fields of all chunks in one array (rows `waves.ID` .. `BYTES`:
# selecting, appending or logging chunks is one call, not one per field). An interval's waves
# run compiled (`waves.interval`): they move a few hundred chunks among a few dozen nodes, sizes
# at which numpy's fixed cost per call outweighs the work many times.

DROP_REASONS = ("buffer_full", "node_failed", "destination_failed")
_UNBOUNDED = np.int64(1) << 62  # the base's buffer (and the budget of a link nobody uses)


class Transport:
    """Messages in bounded buffers, moved toward their destination over the routing tree.

    Uplink messages (robot -> base) and downlink messages (base -> robot) share each link's
    capacity; downlink goes first in every interval (commands are small and urgent). A message
    generated where it does not fit is dropped whole ("buffer_full"); relays apply back-pressure
    instead of dropping (the link layer only forwards what the next buffer can hold). A failed
    node's buffer is lost ("node_failed"), and so is everything still addressed to it
    ("destination_failed"). Delivered chunks carry their creation time, so latency is known to
    the resolution of the interval (delivery is stamped at the interval's end).

    Message state is a table with one column per (message, holder) chunk: `_chunks` (5, K)
    int64 with rows `waves.ID, SRC, DST, HOLDER, BYTES`, and `_created` (K,) float64 (s).
    """

    def __init__(self, n_nodes: int, buffer_bytes: int | np.ndarray, base: int = 0):
        if not (isinstance(n_nodes, int | np.integer) and n_nodes >= 1):
            raise ConfigError("radio.n_nodes", n_nodes, "must be a positive integer")
        if not (0 <= base < n_nodes):
            raise ConfigError("radio.base", base, f"must be a node index in [0, {n_nodes})")
        cap = np.broadcast_to(np.asarray(buffer_bytes), (n_nodes,)).astype(np.int64).copy()
        if (cap < 0).any():
            raise ConfigError("radio.buffer_bytes", buffer_bytes, "must be >= 0 bytes")
        cap[base] = _UNBOUNDED
        self.n_nodes = int(n_nodes)
        self.base = int(base)
        self.capacity_bytes = cap
        self.alive = np.ones(n_nodes, bool)
        self._chunks = np.zeros((5, 0), np.int64)
        self._created = np.zeros(0, np.float64)
        self._next_id = 0
        self.generated_bytes = 0
        self.dropped_bytes = dict.fromkeys(DROP_REASONS, 0)
        self.delivered_bytes = 0
        # Delivered rows, as columns with spare room at the end (doubled when full) so that
        # recording and reading them costs the new rows only, not the whole history:
        # (msg_id, src, dst, bytes) int64 and (created_s, delivered_s) float64.
        self._delivered_int = np.zeros((4, 0), np.int64)
        self._delivered_s = np.zeros((2, 0), np.float64)
        self._n_delivered = 0

    # ---- bookkeeping -----------------------------------------------------------------------
    def buffered(self) -> np.ndarray:
        """Bytes held by each node (N,)."""
        c = self._chunks
        return np.bincount(c[HOLDER], weights=c[BYTES], minlength=self.n_nodes).astype(np.int64)

    @property
    def buffered_bytes(self) -> int:
        return int(self._chunks[BYTES].sum())

    def ledger(self) -> dict[str, object]:
        """Totals in bytes: generated, delivered, buffered, dropped by reason."""
        return {
            "generated": self.generated_bytes,
            "delivered": self.delivered_bytes,
            "buffered": self.buffered_bytes,
            "dropped": dict(self.dropped_bytes),
        }

    def conserved(self) -> bool:
        """generated == delivered + buffered + dropped, exactly (integer bytes)."""
        total = self.delivered_bytes + self.buffered_bytes + sum(self.dropped_bytes.values())
        return total == self.generated_bytes

    def delivered(self) -> dict[str, np.ndarray]:
        """Every delivered chunk: msg_id, src, dst, bytes, created_s, delivered_s (arrays)."""
        # views of the rows recorded so far; a recorded row is never written again
        n = self._n_delivered
        i, s = self._delivered_int, self._delivered_s
        return {
            "msg_id": i[0, :n],
            "src": i[1, :n],
            "dst": i[2, :n],
            "bytes": i[3, :n],
            "created_s": s[0, :n],
            "delivered_s": s[1, :n],
        }

    def _log_delivered(
        self, who: np.ndarray, n_bytes: np.ndarray, created: np.ndarray | float, t_s: float
    ) -> None:
        """Append delivered rows: who (3, k) msg_id, src, dst; bytes (k,); created (k,) or one
        time; delivered at t_s."""
        start = self._n_delivered
        end = start + n_bytes.shape[0]
        if end > self._delivered_int.shape[1]:
            room = max(2 * end, 64)
            grown_i, grown_s = np.zeros((4, room), np.int64), np.zeros((2, room))
            grown_i[:, :start] = self._delivered_int[:, :start]
            grown_s[:, :start] = self._delivered_s[:, :start]
            self._delivered_int, self._delivered_s = grown_i, grown_s
        self._delivered_int[:3, start:end] = who
        self._delivered_int[3, start:end] = n_bytes
        self._delivered_s[0, start:end] = created
        self._delivered_s[1, start:end] = t_s
        self._n_delivered = end

    def _keep(self, sel: np.ndarray) -> None:
        """Keep the chunks selected by a mask or an index array (in that order)."""
        if sel.dtype == bool:
            sel = sel.nonzero()[0]
        self._chunks = self._chunks.take(sel, axis=1)
        self._created = self._created[sel]

    def _append(self, chunks: np.ndarray, created: np.ndarray) -> None:
        """Add chunks (5, k) (rows as `_chunks`) created at `created` (k,) after the others."""
        self._chunks = np.concatenate([self._chunks, chunks], axis=1)
        self._created = np.concatenate([self._created, created])

    # ---- traffic in ------------------------------------------------------------------------
    def generate(
        self,
        src: int | np.ndarray,
        n_bytes: int | np.ndarray,
        t_s: float,
        dst: int | np.ndarray | None = None,
    ) -> np.ndarray:
        """New messages of `n_bytes` at nodes `src` for `dst` (default the base), at `t_s`.

        Returns their ids (K,), -1 for messages dropped: at a failed node ("node_failed"), or
        not fitting whole in the source's free buffer ("buffer_full"; several messages at one
        node are taken in order while the running total fits). Downlink: ``src=base``.
        """
        nb = np.asarray(n_bytes)
        if nb.dtype.kind not in "iu" or np.count_nonzero(nb < 0):  # signed or unsigned ints
            raise ConfigError("radio.n_bytes", n_bytes, "must be whole numbers of bytes >= 0")
        src, nb, dst_a = _int64_rows(src, nb, self.base if dst is None else dst)
        k = src.size
        for name, v in (("src", src), ("dst", dst_a)):
            if k and (int(v.min()) < 0 or int(v.max()) >= self.n_nodes):
                raise ConfigError(
                    f"radio.{name}", v.tolist(), f"node indices in [0, {self.n_nodes})"
                )
        ids = self._next_id + np.arange(k, dtype=np.int64)
        self._next_id += k
        self.generated_bytes += int(nb.sum())
        ok = self.alive[src]
        self.dropped_bytes["node_failed"] += int(nb[~ok].sum())
        # a message to a node already failed can never arrive
        dead_dst = ok & ~self.alive[dst_a]
        self.dropped_bytes["destination_failed"] += int(nb[dead_dst].sum())
        ok &= ~dead_dst
        fits = self._fits(src, np.where(ok, nb, 0))
        full = ok & ~fits
        self.dropped_bytes["buffer_full"] += int(nb[full].sum())
        ok &= fits
        ids = np.where(ok, ids, -1)
        # delivered on the spot (a message to itself); zero-byte messages carry nothing
        here = ok & (src == dst_a)
        live = ok & ~here & (nb > 0)
        if np.count_nonzero(here):
            self.delivered_bytes += int(nb[here].sum())
            who = np.array([ids[here], src[here], dst_a[here]])
            self._log_delivered(who, nb[here], float(t_s), float(t_s))
        if np.count_nonzero(live):
            # a new message's chunk is held by its source
            chunks = np.array([ids, src, dst_a, src, nb])[:, live]
            self._append(chunks, np.full(chunks.shape[1], float(t_s)))
        return ids

    def _fits(self, src: np.ndarray, n_bytes: np.ndarray) -> np.ndarray:
        """Whether each new message (K,) of n_bytes at node src fits in its source's free
        buffer, with the messages of one node taken in the order given (running total)."""
        order = src.argsort(kind="stable")
        s_sorted, b_sorted = src[order], n_bytes[order]
        # integer bytes: the running total of a node's messages is the running total of all
        # minus that before the node's first message (found by a search: s_sorted is sorted)
        cs = b_sorted.cumsum()
        start = s_sorted.searchsorted(s_sorted)
        running = cs - (cs - b_sorted)[start]
        fits = np.empty(src.size, bool)
        fits[order] = running <= (self.capacity_bytes - self.buffered())[s_sorted]
        return fits

    def fail(self, nodes: int | np.ndarray) -> None:
        """Nodes fail: their buffers are lost, and messages addressed to them are dropped."""
        nodes = np.atleast_1d(np.asarray(nodes, np.int64))
        if nodes.size and (nodes.min() < 0 or nodes.max() >= self.n_nodes):
            raise ConfigError("radio.fail", nodes.tolist(), f"node indices in [0, {self.n_nodes})")
        self.alive[nodes] = False
        c = self._chunks
        at_dead = ~self.alive[c[HOLDER]]
        self.dropped_bytes["node_failed"] += int(c[BYTES][at_dead].sum())
        to_dead = ~at_dead & ~self.alive[c[DST]]
        self.dropped_bytes["destination_failed"] += int(c[BYTES][to_dead].sum())
        self._keep(~(at_dead | to_dead))

    # ---- one interval ----------------------------------------------------------------------
    def step(self, links: Links, routes: Routes, t_s: float, dt_s: float) -> None:
        """Move data for the interval [t_s, t_s + dt_s] over `routes` (built from `links`)."""
        n = self.n_nodes
        if links.n_nodes != n or routes.next_hop.shape[0] != n:
            raise ConfigError("radio.links", links.n_nodes, f"must cover the {n} transport nodes")
        if routes.base != self.base:
            raise ConfigError("radio.routes.base", routes.base, f"must be the base, {self.base}")
        if not (dt_s >= 0):
            raise ConfigError("radio.dt_s", dt_s, "must be >= 0 s")
        depth = routes.hops
        if np.count_nonzero(self.alive) < n and np.count_nonzero(depth[~self.alive] >= 0):
            raise ConfigError(
                "radio.routes",
                "through failed nodes",
                "build links with alive=transport.alive after a failure",
            )
        if self._chunks.shape[1] == 0 or dt_s == 0 or int(depth.max()) <= 0:
            return
        self._chunks, self._created, who, n_bytes, created = interval(
            self._chunks, self._created, depth, routes.next_hop, _checked_pairs(links),
            links.goodput_bps, float(dt_s), self.capacity_bytes, self.base,
        )  # fmt: skip
        if n_bytes.size:
            self._log_delivered(who, n_bytes, created, float(t_s + dt_s))
            self.delivered_bytes += int(n_bytes.sum())


def _int64_rows(*values: object) -> np.ndarray:
    """The values broadcast together, as rows of one new int64 array (at least 1-D each).

    What `np.broadcast_arrays` and one cast per value give, in a few C calls (it runs once per
    `Transport.generate`).
    """
    arrays = [np.asarray(v) for v in values]
    shape = np.broadcast(*arrays).shape
    rows = np.empty((len(arrays), *(shape or (1,))), np.int64)
    for row, a in zip(rows, arrays, strict=True):
        row[...] = a
    return rows
