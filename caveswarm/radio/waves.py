"""One interval of the store-and-forward transport (`network.Transport.step`), compiled.

An interval moves a few hundred chunks among a few dozen nodes in waves; at those sizes a
numpy call's fixed cost outweighs its work many times, so the waves run as compiled loops over
the chunk table. The rules (`Transport`'s; docs/model/radio.md):

- Downlink first (commands are small and urgent): every chunk for a node other than the base
  whose holder is on the route to its destination moves one link down that route, wave after
  wave, until none moves.
- Then uplink waves: first every chunk moves from where it is (so data waiting at a relay goes
  before data arriving during the interval), then the chunks that arrived at a relay move on,
  and so on. Uplink chunks climb to their holder's parent; downlink chunks off their
  destination's branch climb until they are on it (for an unreachable destination they wait).
- In a wave each link's budget (bytes for the interval) is filled oldest first: by creation
  time, then message id, then the order of the chunk table. A receiver offered more than its
  free buffer takes its offers oldest first, in the same order, until it is full.
- A chunk moved in part splits: the part moved becomes a new chunk at the receiver, appended
  after the others. Data reaching its destination is delivered.
- After the interval, empty chunks are dropped and the chunks of one message at one node are
  merged (the table is then in (message, holder) order).

Bytes are integers throughout, so every sum is exact.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Rows of the chunk table (int64, one column per chunk), as in `network.Transport._chunks`.
ID, SRC, DST, HOLDER, BYTES = range(5)


@njit(cache=True, nogil=True)
def interval(chunks, created, depth, parent, pairs, goodput_bps, dt_s, capacity, base):
    """Move data for one interval of ``dt_s`` seconds. ``chunks`` (5, K) int64 and
    ``created`` (K,) float64 (s) are the chunk table; ``depth`` and ``parent`` (N,) the
    routing tree (links to the base and next hop, -1 off the tree); ``pairs`` (M, 2) and
    ``goodput_bps`` (M,) the links; ``capacity`` (N,) the nodes' buffers (bytes).

    A tree link (c, parent[c]) may carry floor(goodput dt / 8) bytes in the interval (the
    others carry nothing); a node's free buffer is its capacity less the bytes it holds.

    Returns the new chunk table and creation times, and what was delivered, in the order of
    delivery: (3, R) message id, source and destination; (R,) bytes; (R,) creation times.
    """
    budget = np.zeros(parent.shape[0], np.int64)
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        cap = np.int64(np.floor(goodput_bps[k] * (dt_s / 8.0)))
        if parent[a] == b:
            budget[a] = cap
        if parent[b] == a:
            budget[b] = cap
    free = capacity.copy()
    for k in range(chunks.shape[1]):
        free[chunks[HOLDER, k]] -= chunks[BYTES, k]
    K = chunks.shape[1]
    room = max(2 * K, 16)
    c = np.empty((5, room), np.int64)
    c[:, :K] = chunks
    cr = np.empty(room)
    cr[:K] = created
    rec = np.empty((4, 16), np.int64)
    rec_t = np.empty(16)
    n, n_rec = K, 0
    downlink = False
    for k in range(K):
        downlink |= chunks[DST, k] != base
    if downlink:
        rows = np.flatnonzero(chunks[DST] != base)
        while rows.size:
            keep = np.zeros(rows.size, np.bool_)
            for q in range(rows.size):
                keep[q] = _on_route(c[HOLDER, rows[q]], c[DST, rows[q]], depth, parent)
            rows = rows[keep]
            nxt = np.empty(rows.size, np.int64)
            for q in range(rows.size):  # the holder's child on the route to the destination
                d = c[DST, rows[q]]
                nxt[q] = _ancestor(d, depth[d] - depth[c[HOLDER, rows[q]]] - 1, parent)
            c, cr, n, rec, rec_t, n_rec, rows = _move(
                c, cr, n, rec, rec_t, n_rec, rows, nxt, nxt, False, budget, free
            )
    rows = np.arange(n)
    while rows.size:
        up = np.zeros(rows.size, np.bool_)
        for q in range(rows.size):
            h, d = c[HOLDER, rows[q]], c[DST, rows[q]]
            # only tree links (a node at depth >= 1 to its parent) have any budget
            up[q] = budget[h] > 0
            if downlink and d != base:
                up[q] &= depth[d] >= 0 and not _on_route(h, d, depth, parent)
        rows = rows[up]
        holder = c[HOLDER][rows]
        c, cr, n, rec, rec_t, n_rec, rows = _move(
            c, cr, n, rec, rec_t, n_rec, rows, parent[holder], holder, True, budget, free
        )
    c, cr = _compact(c[:, :n], cr[:n], parent.shape[0])
    return c, cr, rec[:3, :n_rec].copy(), rec[3, :n_rec].copy(), rec_t[:n_rec].copy()


@njit(cache=True, nogil=True)
def _move(c, cr, n, rec, rec_t, n_rec, rows, nxt, link, from_link, budget, free):
    """One wave: send the bytes of chunks ``rows`` to ``nxt`` over the links of children
    ``link``, oldest first within each link's budget and each receiver's free buffer.
    ``from_link``: the holder is the link's child (uplink), else its parent (downlink).
    Returns the (possibly grown) tables and counts, and the chunks that arrived at a relay
    (not their destination), which may move on in the next wave."""
    order = _oldest_first(link, cr[rows], c[ID][rows])
    rows, nxt, link = rows[order], nxt[order], link[order]
    m = rows.size
    b = c[BYTES][rows]
    final = nxt == c[DST][rows]
    send = _fill(link, b, budget)
    into = ~final & (send > 0)
    want = np.zeros(free.size, np.int64)
    for q in range(m):
        if into[q]:
            want[nxt[q]] += send[q]
    if np.any(want > free):  # receivers offered more than they hold: oldest first per receiver
        sub = np.flatnonzero(into)
        sub = sub[_oldest_first(nxt[sub], cr[rows[sub]], c[ID][rows[sub]])]
        send[sub] = _fill(nxt[sub], send[sub], free)
    arrived = np.empty(m, np.int64)
    n_arr = 0
    for q in range(m):
        s = send[q]
        if s <= 0:
            continue
        r = rows[q]
        budget[link[q]] -= s
        free[link[q] if from_link else c[HOLDER, r]] += s
        if final[q]:
            if n_rec == rec.shape[1]:
                rec, rec_t = _grown2(rec, rec_t)
            rec[0, n_rec], rec[1, n_rec], rec[2, n_rec] = c[ID, r], c[SRC, r], c[DST, r]
            rec[3, n_rec] = s
            rec_t[n_rec] = cr[r]
            n_rec += 1
            c[BYTES, r] -= s
            continue
        free[nxt[q]] -= s
        if s == b[q]:
            c[HOLDER, r] = nxt[q]
            arrived[n_arr] = r
            n_arr += 1
    for q in range(m):  # the parts moved: new chunks at the receivers, in this order
        s = send[q]
        if s <= 0 or final[q] or s == b[q]:
            continue
        r = rows[q]
        if n == c.shape[1]:
            c, cr = _grown2(c, cr)
        c[BYTES, r] -= s
        c[:, n] = c[:, r]
        c[HOLDER, n], c[BYTES, n] = nxt[q], s
        cr[n] = cr[r]
        arrived[n_arr] = n  # (a row either arrives whole or in part: n_arr stays <= m)
        n_arr += 1
        n += 1
    return c, cr, n, rec, rec_t, n_rec, arrived[:n_arr]


@njit(cache=True, nogil=True)
def _oldest_first(group, created, msg_id):
    """Stable order by group, then creation time, then message id (np.lexsort's order)."""
    o = np.argsort(msg_id, kind="mergesort")
    o = o[np.argsort(created[o], kind="mergesort")]
    return o[np.argsort(group[o], kind="mergesort")]


@njit(cache=True, nogil=True)
def _fill(group, b, cap):
    """Bytes of each item (rows sorted by group) that fit in its group's ``cap[group]``,
    filled in order: an item gets what the items before it in its group left."""
    out = np.empty(b.size, np.int64)
    ahead = 0
    for q in range(b.size):
        if q == 0 or group[q] != group[q - 1]:
            ahead = 0
        out[q] = min(max(cap[group[q]] - ahead, 0), b[q])
        ahead += b[q]
    return out


@njit(cache=True, nogil=True)
def _ancestor(v, k, parent):
    """The node k links up the tree from v (the base, or an unreachable node, stays put)."""
    for _ in range(k):
        if parent[v] >= 0:
            v = parent[v]
    return v


@njit(cache=True, nogil=True)
def _on_route(holder, dst, depth, parent):
    """Is ``holder`` on the route from the base to ``dst`` (an ancestor of it)?"""
    dd, hd = depth[dst], depth[holder]
    return dd > hd and hd >= 0 and _ancestor(dst, dd - hd, parent) == holder


@njit(cache=True, nogil=True)
def _grown2(a, t):
    """A 2-D table and its 1-D companion with twice the columns, the first ones kept."""
    k = a.shape[1]
    a2 = np.empty((a.shape[0], 2 * k), a.dtype)
    a2[:, :k] = a
    t2 = np.empty(2 * k, t.dtype)
    t2[:k] = t
    return a2, t2


@njit(cache=True, nogil=True)
def _compact(c, cr, n_nodes):
    """Drop empty chunks and merge the chunks of one message at one node (fresh arrays).

    Chunks that share (message, holder) differ in their bytes alone, so which of them stands
    for the merged one makes no difference."""
    keep = np.flatnonzero(c[BYTES] > 0)
    c, cr = c[:, keep], cr[keep]
    if keep.size < 2:
        return c.copy(), cr.copy()
    key = c[ID] * n_nodes + c[HOLDER]
    order = np.argsort(key, kind="mergesort")
    key = key[order]
    first = np.ones(key.size, np.bool_)
    first[1:] = key[1:] != key[:-1]
    starts = np.flatnonzero(first)
    if starts.size == key.size:
        return c.copy(), cr.copy()
    total = np.zeros(starts.size, np.int64)
    g = -1
    for q in range(key.size):
        g += first[q]
        total[g] += c[BYTES, order[q]]
    pick = order[starts]
    out = c[:, pick]
    out[BYTES] = total
    return out, cr[pick]
