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
