"""The radio layer's compiled kernels (links, network, waves), each against a numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from caveswarm.radio import waves
from caveswarm.radio.links import _close_pair_keys
from caveswarm.radio.network import _fewest_hop_tree


def test_close_pairs_are_every_pair_in_range():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0.0, 60.0, (120, 3))
    live = rng.random(120) > 0.2
    got = _close_pair_keys(pos, live, 30.0**2)
    d2 = ((pos[:, None] - pos[None]) ** 2).sum(axis=2)
    i, j = np.nonzero(np.triu(d2 <= 30.0**2, k=1) & live[:, None] & live[None, :])
    np.testing.assert_array_equal(got, np.sort(i * 120 + j))


@pytest.mark.parametrize("seed", range(5))
def test_fewest_hop_tree_is_bfs_with_the_lowest_index_rule(seed):
    rng = np.random.default_rng(seed)
    n = 40
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.08])
    next_hop, hops = _fewest_hop_tree(pairs, n, 0)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    d = shortest_path(g, directed=False, unweighted=True, indices=0)
    want_hops = np.where(np.isfinite(d), d, -1).astype(np.int64)
    np.testing.assert_array_equal(hops, want_hops)
    adj = np.zeros((n, n), bool)
    adj[pairs[:, 0], pairs[:, 1]] = adj[pairs[:, 1], pairs[:, 0]] = True
    for v in range(n):
        nearer = np.flatnonzero(adj[v] & (want_hops == want_hops[v] - 1) & (want_hops >= 0))
        want = nearer.min() if want_hops[v] > 0 else -1
        assert next_hop[v] == want


def test_oldest_first_is_lexsort():
    rng = np.random.default_rng(1)
    group = rng.integers(0, 5, 300)
    created = rng.integers(0, 20, 300).astype(float)
    msg = rng.integers(0, 50, 300)
    np.testing.assert_array_equal(
        waves._oldest_first(group, created, msg), np.lexsort((msg, created, group))
    )


def test_fill_gives_each_item_what_its_group_left():
    rng = np.random.default_rng(2)
    group = np.sort(rng.integers(0, 6, 200))
    b = rng.integers(0, 50, 200)
    cap = rng.integers(0, 400, 6)
    ahead = np.cumsum(b) - b  # bytes of the items before, per group
    first = np.searchsorted(group, group)
    ahead = ahead - ahead[first]
    np.testing.assert_array_equal(waves._fill(group, b, cap), np.clip(cap[group] - ahead, 0, b))


def test_ancestor_and_on_route_walk_the_tree():
    parent = np.array([-1, 0, 1, 2, 1, 0, -1])  # node 6 is off the tree
    depth = np.array([0, 1, 2, 3, 2, 1, -1])

    def up(v, k):
        for _ in range(k):
            v = parent[v] if parent[v] >= 0 else v
        return v

    for v in range(7):
        for k in range(5):
            assert waves._ancestor(v, k, parent) == up(v, k)
        for h in range(7):
            want = depth[v] > depth[h] >= 0 and up(v, depth[v] - depth[h]) == h
            assert waves._on_route(h, v, depth, parent) == want


def test_grown_and_compact_tables():
    a = np.arange(12, dtype=np.int64).reshape(3, 4)
    t = np.arange(4.0)
    a2, t2 = waves._grown2(a, t)
    assert a2.shape == (3, 8) and t2.shape == (8,)
    np.testing.assert_array_equal(a2[:, :4], a)
    np.testing.assert_array_equal(t2[:4], t)
    rng = np.random.default_rng(3)
    K, n_nodes = 80, 6
    c = np.zeros((5, K), np.int64)
    c[waves.ID] = rng.integers(0, 10, K)
    c[waves.HOLDER] = rng.integers(0, n_nodes, K)
    c[waves.BYTES] = rng.integers(0, 4, K)  # some empty
    cr = c[waves.ID] * 1.5  # one creation time per message
    out, out_cr = waves._compact(c, cr, n_nodes)
    key = c[waves.ID] * n_nodes + c[waves.HOLDER]
    live = c[waves.BYTES] > 0
    u, inv = np.unique(key[live], return_inverse=True)
    np.testing.assert_array_equal(out[waves.ID] * n_nodes + out[waves.HOLDER], u)
    np.testing.assert_array_equal(out[waves.BYTES], np.bincount(inv, c[waves.BYTES][live]))
    np.testing.assert_array_equal(out_cr, out[waves.ID] * 1.5)


# ------------------------------------------------------------------ one interval of the waves


def _interval_reference(chunks, created, depth, parent, pairs, goodput, dt_s, capacity, base):
    """`waves.interval` in plain Python, from the rules in the waves module's docstring: a list
    of chunks [id, src, dst, holder, bytes, created], moved wave by wave."""
    budget = [0] * len(parent)
    for (a, b), gp in zip(pairs.tolist(), goodput.tolist(), strict=True):
        cap = int(np.floor(gp * (dt_s / 8.0)))
        if parent[a] == b:
            budget[a] = cap
        if parent[b] == a:
            budget[b] = cap
    tab = [[*map(int, chunks[:, k]), float(created[k])] for k in range(chunks.shape[1])]
    free = [int(c) for c in capacity]
    for ch in tab:
        free[ch[3]] -= ch[4]
    delivered = []

    def up(v, k):
        for _ in range(k):
            v = parent[v] if parent[v] >= 0 else v
        return v

    def on_route(h, d):
        return depth[d] > depth[h] >= 0 and up(d, depth[d] - depth[h]) == h

    def fill(items, cap_of):  # items: (group, bytes) in order; what fits of each
        out, ahead, last = [], 0, None
        for grp, nb in items:
            ahead = 0 if grp != last else ahead
            out.append(min(max(cap_of[grp] - ahead, 0), nb))
            ahead, last = ahead + nb, grp
        return out

    def wave(rows, nxt, link, from_link):
        order = sorted(range(len(rows)), key=lambda q: (link[q], tab[rows[q]][5], tab[rows[q]][0]))
        rows, nxt, link = ([x[q] for q in order] for x in (rows, nxt, link))
        b = [tab[r][4] for r in rows]
        final = [nxt[q] == tab[r][2] for q, r in enumerate(rows)]
        send = fill(list(zip(link, b, strict=True)), budget)
        into = [not final[q] and send[q] > 0 for q in range(len(rows))]
        want = [0] * len(free)
        for q in range(len(rows)):
            want[nxt[q]] += send[q] if into[q] else 0
        if any(w > f for w, f in zip(want, free, strict=True)):
            sub = [q for q in range(len(rows)) if into[q]]
            sub.sort(key=lambda q: (nxt[q], tab[rows[q]][5], tab[rows[q]][0]))
            for q, s in zip(sub, fill([(nxt[q], send[q]) for q in sub], free), strict=True):
                send[q] = s
        arrived = []
        for q, r in enumerate(rows):
            s = send[q]
            if s <= 0:
                continue
            budget[link[q]] -= s
            free[link[q] if from_link else tab[r][3]] += s
            if final[q]:
                delivered.append((tab[r][0], tab[r][1], tab[r][2], s, tab[r][5]))
                tab[r][4] -= s
                continue
            free[nxt[q]] -= s
            if s == b[q]:
                tab[r][3] = nxt[q]
                arrived.append(r)
        for q, r in enumerate(rows):
            s = send[q]
            if s <= 0 or final[q] or s == b[q]:
                continue
            tab[r][4] -= s
            tab.append([tab[r][0], tab[r][1], tab[r][2], nxt[q], s, tab[r][5]])
            arrived.append(len(tab) - 1)
        return arrived

    downlink = any(ch[2] != base for ch in tab)
    rows = [k for k, ch in enumerate(tab) if ch[2] != base] if downlink else []
    while rows:
        rows = [r for r in rows if on_route(tab[r][3], tab[r][2])]
        nxt = [up(tab[r][2], depth[tab[r][2]] - depth[tab[r][3]] - 1) for r in rows]
        rows = wave(rows, nxt, nxt, False)
    rows = list(range(len(tab)))
    while rows:
        keep = []
        for r in rows:
            h, d = tab[r][3], tab[r][2]
            ok = budget[h] > 0
            if downlink and d != base:
                ok = ok and depth[d] >= 0 and not on_route(h, d)
            if ok:
                keep.append(r)
        rows = wave(keep, [parent[tab[r][3]] for r in keep], [tab[r][3] for r in keep], True)
    live = [ch for ch in tab if ch[4] > 0]
    keys = [ch[0] * len(parent) + ch[3] for ch in live]
    if len(live) >= 2 and len(set(keys)) < len(keys):  # merge one message's chunks at a node
        merged = {}
        for k in sorted(range(len(live)), key=lambda q: keys[q]):
            if keys[k] in merged:
                merged[keys[k]][4] += live[k][4]
            else:
                merged[keys[k]] = list(live[k])
        live = list(merged.values())
    return live, delivered


@pytest.mark.parametrize("seed", range(40))
def test_interval_matches_the_reference(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 12))
    parent = np.full(n, -1, np.int64)
    depth = np.full(n, -1, np.int64)
    depth[0] = 0
    for v in range(1, n):  # a random tree on the reachable nodes, some nodes off it
        if rng.random() < 0.85:
            parent[v] = rng.choice(np.flatnonzero(depth >= 0))
            depth[v] = depth[parent[v]] + 1
    tree = [(v, int(parent[v])) for v in range(n) if parent[v] >= 0]
    extra = [(int(a), int(b)) for a, b in rng.integers(0, n, (3, 2)) if a != b]
    pairs = np.array(tree + extra, np.int64).reshape(-1, 2)
    goodput = rng.uniform(0.0, 4000.0, len(pairs))
    K = int(rng.integers(0, 30))
    chunks = np.zeros((5, K), np.int64)
    chunks[waves.ID] = rng.integers(0, 12, K)
    chunks[waves.SRC] = rng.integers(0, n, K)
    chunks[waves.DST] = np.where(rng.random(K) < 0.7, 0, rng.integers(0, n, K))
    chunks[waves.HOLDER] = rng.integers(0, n, K)
    chunks[waves.BYTES] = rng.integers(1, 400, K)
    created = rng.integers(0, 8, K).astype(float)
    held = np.bincount(chunks[waves.HOLDER], chunks[waves.BYTES], minlength=n).astype(np.int64)
    capacity = held + rng.integers(0, 600, n)
    args = (chunks, created, depth, parent, pairs, goodput, 1.0, capacity, 0)
    c, cr, rec, rec_b, rec_t = waves.interval(*args)
    live, delivered = _interval_reference(*args)
    got = [[*map(int, c[:, k]), float(cr[k])] for k in range(c.shape[1])]
    assert got == live
    log = [(*map(int, rec[:, k]), int(rec_b[k]), float(rec_t[k])) for k in range(rec.shape[1])]
    assert log == [tuple(d) for d in delivered]
