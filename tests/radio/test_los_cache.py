"""The line-of-sight cache of the link models, the direct unit-weight adjacency and the World's
reuse of routes: each gives bit for bit what the plain computation gives."""

from __future__ import annotations

import copy

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix

from caveswarm.radio.links import Links, LosCache, disk_los, log_distance
from caveswarm.radio.network import adjacency, routes_to_base, same_graph


class CountingOccluder:
    """Wraps an occluder and records the segments it was asked about."""

    def __init__(self, inner):
        self.inner = inner
        self.asked: list[np.ndarray] = []

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        self.asked.append(np.hstack([a, b]))
        return self.inner.occluded(a, b)


def _same_links(x: Links, y: Links) -> None:
    assert x.n_nodes == y.n_nodes
    for name in ("pairs", "dist_m", "los", "quality", "rate_bps", "snr_db"):
        u, v = getattr(x, name), getattr(y, name)
        assert u.dtype == v.dtype and u.shape == v.shape, name
        assert u.tobytes() == v.tobytes(), name


def _walls(box_occluder):
    # two slabs across a 60 m box: many pairs blocked, many clear
    return box_occluder(
        [((20.0, -1.0, -1.0), (21.0, 40.0, 6.0)), ((40.0, 10.0, -1.0), (41.0, 61.0, 6.0))]
    )


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(0, 25))
def test_cached_disk_los_equals_fresh_through_moves_and_failures(box_occluder, seed, n):
    rng = np.random.default_rng(seed)
    occ = _walls(box_occluder)
    cache = LosCache()
    pos = rng.uniform([0, 0, 0], [60, 60, 5], size=(n, 3))
    alive = np.ones(n, bool)
    for _ in range(12):
        got = disk_los(pos, occ, alive=alive, los_cache=cache)
        _same_links(got, disk_los(pos, occ, alive=alive))
        # the next call: a few nodes move (some back onto another node), some fail
        if n:
            moved = rng.choice(n, size=rng.integers(0, min(n, 3) + 1), replace=False)
            pos = pos.copy()
            pos[moved] = rng.uniform([0, 0, 0], [60, 60, 5], size=(moved.size, 3))
            if rng.random() < 0.3:
                pos[moved[:1]] = pos[rng.integers(n)]
            if rng.random() < 0.2:
                alive = alive.copy()
                alive[rng.integers(n)] = False


def test_cache_asks_only_about_pairs_with_a_moved_end(box_occluder):
    rng = np.random.default_rng(3)
    occ = CountingOccluder(_walls(box_occluder))
    cache = LosCache()
    pos = rng.uniform([0, 0, 0], [60, 60, 5], size=(20, 3))
    disk_los(pos, occ, los_cache=cache)
    assert occ.asked[-1].shape[0] == disk_los(pos, None).n_links  # the first call asks all
    occ.asked.clear()
    disk_los(pos, occ, los_cache=cache)
    assert occ.asked == []  # nothing moved: nothing asked
    pos = pos.copy()
    pos[7] += 0.25
    disk_los(pos, occ, los_cache=cache)
    (asked,) = occ.asked
    # every segment asked has node 7's new position at one end
    assert asked.shape[0] > 0
    assert (np.all(asked[:, :3] == pos[7], axis=1) | np.all(asked[:, 3:] == pos[7], axis=1)).all()


def test_negative_zero_counts_as_a_move(box_occluder):
    occ = CountingOccluder(_walls(box_occluder))
    cache = LosCache()
    pos = np.array([[0.0, 1.0, 1.0], [5.0, 1.0, 1.0], [9.0, 2.0, 1.0]])
    disk_los(pos, occ, los_cache=cache)
    occ.asked.clear()
    pos = pos.copy()
    pos[0, 0] = -0.0  # equal as a number, not as bytes: asked again, to be exact
    disk_los(pos, occ, los_cache=cache)
    assert occ.asked and occ.asked[0].shape[0] == 2


def test_cache_is_per_cave(box_occluder, no_walls):
    occ = _walls(box_occluder)
    cache = LosCache()
    pos = np.array([[15.0, 5.0, 1.0], [25.0, 5.0, 1.0]])  # across the first slab
    assert disk_los(pos, occ, los_cache=cache).n_links == 0
    assert disk_los(pos, no_walls, los_cache=cache).n_links == 1
    assert disk_los(pos, None, los_cache=cache).n_links == 1
    assert disk_los(pos, occ, los_cache=cache).n_links == 0


def test_cache_results_are_the_callers_own(box_occluder):
    occ = _walls(box_occluder)
    cache = LosCache()
    pos = np.random.default_rng(1).uniform([0, 0, 0], [30, 30, 5], size=(10, 3))
    first = disk_los(pos, occ, los_cache=cache)
    want = disk_los(pos, occ)
    first.dist_m[:] = -1.0  # a caller scribbling on its links does not reach the cache
    _same_links(disk_los(pos, occ, los_cache=cache), want)


def test_deep_copied_cache_is_independent(box_occluder):
    occ = _walls(box_occluder)
    rng = np.random.default_rng(5)
    pos = rng.uniform([0, 0, 0], [60, 60, 5], size=(15, 3))
    cache = LosCache()
    disk_los(pos, occ, los_cache=cache)
    twin = copy.deepcopy(cache)
    other = pos.copy()
    other[:5] = rng.uniform([0, 0, 0], [60, 60, 5], size=(5, 3))
    _same_links(disk_los(other, occ, los_cache=twin), disk_los(other, occ))
    # the original still holds its own positions' answers
    _same_links(disk_los(pos, occ, los_cache=cache), disk_los(pos, occ))
    _same_links(disk_los(pos, occ, los_cache=twin), disk_los(pos, occ))


def test_cached_log_distance_equals_fresh(box_occluder):
    occ = _walls(box_occluder)
    cache = LosCache()
    rng = np.random.default_rng(11)
    pos = rng.uniform([0, 0, 0], [60, 60, 5], size=(18, 3))
    for _ in range(6):
        got = log_distance(pos, occ, rng=np.random.default_rng(2), los_cache=cache)
        _same_links(got, log_distance(pos, occ, rng=np.random.default_rng(2)))
        pos = pos.copy()
        pos[rng.integers(18)] = rng.uniform([0, 0, 0], [60, 60, 5])


def _coo_adjacency(links: Links) -> csr_matrix:
    """The reference: scipy's COO -> CSR conversion of both directions, weight 1."""
    i, j, n = links.pairs[:, 0], links.pairs[:, 1], links.n_nodes
    w = np.ones(2 * links.n_links)
    return csr_matrix((w, (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 30),
    edges=st.lists(st.tuples(st.integers(0, 29), st.integers(0, 29)), max_size=80),
)
def test_unit_adjacency_equals_scipys_conversion(n, edges):
    # raw pairs, repeats and self-links included (the direct path must hand those on)
    pairs = np.array([(a % n, b % n) for a, b in edges], np.int64).reshape(-1, 2)
    m = pairs.shape[0]
    links = Links(n, pairs, np.ones(m), np.ones(m, bool), np.ones(m), np.ones(m), np.zeros(m))
    got, want = adjacency(links, "hops"), _coo_adjacency(links)
    want.sort_indices()
    assert got.shape == want.shape
    assert got.indices.dtype == want.indices.dtype and got.indptr.dtype == want.indptr.dtype
    np.testing.assert_array_equal(got.indptr, want.indptr)
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_array_equal(got.data, want.data)


def test_same_graph():
    def links(n, pairs):
        p = np.array(pairs, np.int64).reshape(-1, 2)
        m = p.shape[0]
        return Links(n, p, np.arange(m, dtype=float), np.ones(m, bool), np.ones(m), np.ones(m))

    a = links(4, [(0, 1), (1, 2)])
    assert same_graph(a, links(4, [(0, 1), (1, 2)]))
    assert not same_graph(a, links(5, [(0, 1), (1, 2)]))
    assert not same_graph(a, links(4, [(0, 1), (1, 3)]))
    assert not same_graph(a, links(4, [(0, 1)]))
    assert same_graph(links(3, []), links(3, []))


def test_world_links_equal_a_fresh_computation_through_a_mission():
    """World.links (LOS cache, routes kept when no link changed) against the plain link model
    and routes at every step of a short mission, and the same after a deep copy."""
    from caveswarm.config import Scenario
    from caveswarm.policies import BucketBrigade
    from caveswarm.sim.rockfalls import cut_links
    from caveswarm.sim.world import FAILED, World

    s = Scenario.load("paper_250m").with_overrides(
        {
            "cave.length_m": 120.0,
            "team.n_robots": 8,
            "mission.resolution_mm2_per_px": 30.0,
            "faults.radio_mtbf_s": 3000.0,
        }
    )
    w = World(s)
    policy = BucketBrigade(stops="paper")
    policy.reset(w)
    kept = 0
    for k in range(400):
        if w.done:
            break
        if k == 60:
            # a mid-mission copy (warm cache) as the env copies its template: sharing the cave
            memo = {id(w.cave): w.cave, id(w.coverage): w.coverage}
            memo.update({id(v): v for v in vars(w.cave).values()})
            old, w = w, copy.deepcopy(w, memo)
            assert w._los_cache is not old._los_cache
            assert w._los_cache._pos is not old._los_cache._pos
            assert w._los_cache._cave() is w.cave  # still recognised: answers reused
        before = w._routes
        links, routes = w.links()
        kept += routes is before
        alive = np.concatenate([[True, True], w.radio_ok & (w.status != FAILED)])
        want = cut_links(w.link_model(w.node_positions, w.cave, alive=alive), w.node_positions,
                         w.cave, w._rock_closed)  # fmt: skip
        _same_links(links, want)
        fresh = routes_to_base(want, base=0, alive=alive)
        for name in ("next_hop", "hops", "cost"):
            assert getattr(routes, name).tobytes() == getattr(fresh, name).tobytes()
        w.step(policy.act(w))
    assert k > 60 and kept > 0
