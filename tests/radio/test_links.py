"""Link models: the disk model against brute force, bends, and the log-distance model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.radio.links import (
    LogDistanceParams,
    disk_los,
    log_distance,
    make_link_model,
    packet_delivery_ratio,
)

# Coordinates on a 0.5 m grid: squared distances are exact, so "within range" has one answer.
grid = st.integers(min_value=0, max_value=120).map(lambda v: v * 0.5)
point = st.tuples(grid, grid, st.integers(0, 8).map(lambda v: v * 0.5))
# Box faces off the grid (and off its diagonals' crossings) so no segment grazes a face or edge.
_LO, _HI = np.array([0.2137, 0.1931, 0.2377]), np.array([0.7411, 0.6873, 0.7129])
box = st.tuples(point, point).map(
    lambda ab: (
        tuple(np.minimum(ab[0], ab[1]) + _LO),
        tuple(np.maximum(ab[0], ab[1]) + _HI),
    )
)


def _inside(p, boxes) -> bool:
    return any(all(lo[k] <= p[k] <= hi[k] for k in range(3)) for lo, hi in boxes)


@settings(max_examples=40, deadline=None)
@given(
    pts=st.lists(point, min_size=0, max_size=14, unique=True),
    boxes=st.lists(box, min_size=1, max_size=3),
    range_m=st.sampled_from([5.0, 12.5, 30.0]),
)
def test_disk_links_iff_in_range_and_unblocked(box_occluder, pts, boxes, range_m):
    # robots stand in free space, never inside the rock
    pts = [p for p in pts if not _inside(p, boxes)]
    occ = box_occluder(boxes)
    pos = np.array(pts, float).reshape(-1, 3)
    links = disk_los(pos, occ, range_m=range_m)
    got = {tuple(p) for p in links.pairs.tolist()}
    want = set()
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            d2 = float(((pos[i] - pos[j]) ** 2).sum())
            if d2 <= range_m**2 and not occ.occluded_exact(pos[i], pos[j]):
                want.add((i, j))
    assert got == want
    assert np.allclose(
        links.dist_m, np.linalg.norm(pos[links.pairs[:, 0]] - pos[links.pairs[:, 1]], axis=1)
    )
    assert (links.pairs[:, 0] < links.pairs[:, 1]).all()


def test_dead_nodes_have_no_links(no_walls):
    pos = np.zeros((5, 3))
    pos[:, 0] = np.arange(5) * 10.0
    alive = np.array([True, True, False, True, True])
    links = disk_los(pos, no_walls, alive=alive)
    assert 2 not in links.pairs
    assert {tuple(p) for p in links.pairs.tolist()} == {(0, 1), (0, 3), (1, 3), (1, 4), (3, 4)}


def test_a_bend_blocks_a_link_distance_allows(corner, no_walls):
    # one robot in the first arm of an L, one round the corner in the second: 12.8 m apart
    a, b = np.array([30.0, 0.0, 1.0]), np.array([38.0, 10.0, 1.0])
    pos = np.vstack([a, b])
    assert np.linalg.norm(a - b) < 30.0
    assert disk_los(pos, no_walls).n_links == 1
    assert disk_los(pos, corner).n_links == 0
    # the same two robots once both are in the second arm see each other again
    assert disk_los(np.vstack([[38.0, 0.0, 1.0], b]), corner).n_links == 1


def test_a_bend_in_a_real_cave_blocks_links(sinuous_cave):
    cave = sinuous_cave
    s = np.arange(0.0, 580.0, 1.0)
    pts = cave.floor_point(s) + np.array([0.0, 0.0, 0.15])
    free = disk_los(pts, None)
    walled = disk_los(pts, cave)
    assert walled.n_links < free.n_links
    lost = {tuple(q) for q in free.pairs.tolist()} - {tuple(q) for q in walled.pairs.tolist()}
    assert lost
    # every pair that lost its link is within range but really blocked by the cave
    lost_a = np.array(sorted(lost))
    assert cave.occluded(pts[lost_a[:, 0]], pts[lost_a[:, 1]]).all()


def test_straight_tube_links_follow_distance(paper_cave_1km):
    cave = paper_cave_1km
    pts = cave.floor_point(np.arange(0.0, 200.0, 10.0)) + np.array([0.0, 0.0, 0.15])
    links = disk_los(pts, cave)
    d = np.abs(links.pairs[:, 0] - links.pairs[:, 1]) * 10.0
    assert d.max() == 30.0
    assert links.n_links == disk_los(pts, None).n_links


def _two(d: float) -> np.ndarray:
    return np.array([[0.0, 0.0, 0.0], [d, 0.0, 0.0]])


def test_log_distance_monotone_in_distance():
    p = LogDistanceParams(max_range_m=200.0, min_quality=1e-12)
    d = np.linspace(1.0, 200.0, 400)
    snr, q = [], []
    for dd in d:
        lk = log_distance(_two(dd), None, params=p)
        snr.append(lk.snr_db[0] if lk.n_links else -np.inf)
        q.append(lk.quality[0] if lk.n_links else 0.0)
    assert np.all(np.diff(snr) < 0)
    assert np.all(np.diff(q) <= 0)
    assert q[0] > 0.99 and q[-1] < q[0]


def test_log_distance_blocked_paths_are_weaker(corner, no_walls):
    p = LogDistanceParams(max_range_m=100.0, min_quality=1e-12)
    pos = np.array([[30.0, 0.0, 1.0], [38.0, 10.0, 1.0]])
    los = log_distance(pos, no_walls, params=p)
    nlos = log_distance(pos, corner, params=p)
    assert los.los[0] and not nlos.los[0]
    assert nlos.snr_db[0] < los.snr_db[0]


def test_log_distance_reproducible_with_seed():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0.0, 60.0, size=(40, 3))
    a = log_distance(pos, None, rng=np.random.default_rng(42))
    b = log_distance(pos, None, rng=np.random.default_rng(42))
    c = log_distance(pos, None, rng=np.random.default_rng(43))
    assert np.array_equal(a.pairs, b.pairs)
    assert np.array_equal(a.snr_db, b.snr_db) and np.array_equal(a.quality, b.quality)
    assert not (a.pairs.shape == c.pairs.shape and np.array_equal(a.snr_db, c.snr_db))
    # without an rng there is no shadowing: deterministic, and no global state is touched
    state = np.random.get_state()[1].copy()  # noqa: NPY002 - checking the legacy global state
    d1 = log_distance(pos, None)
    assert np.array_equal(np.random.get_state()[1], state)  # noqa: NPY002
    assert np.array_equal(d1.snr_db, log_distance(pos, None).snr_db)


def test_log_distance_defaults_match_the_paper_range():
    # SubT's defaults leave a strong line-of-sight link at 30 m; the 30 m cut-off is the paper's
    near = log_distance(_two(29.9), None)
    far = log_distance(_two(30.1), None)
    assert near.n_links == 1 and near.quality[0] > 0.99
    assert far.n_links == 0


def test_packet_delivery_ratio_monotone_in_snr():
    snr = np.linspace(-10.0, 30.0, 200)
    q = packet_delivery_ratio(snr, 1024)
    assert np.all(np.diff(q) >= 0)
    assert q[0] < 1e-6 and q[-1] == pytest.approx(1.0)


def test_corner_mode_counts_turning(sinuous_cave, paper_cave_1km):
    p = LogDistanceParams(nlos="corners", max_range_m=30.0, min_quality=1e-12)
    straight = paper_cave_1km.floor_point(np.array([10.0, 35.0])) + [0, 0, 0.15]
    a = log_distance(straight, paper_cave_1km, params=p)
    ref = log_distance(straight, paper_cave_1km, params=LogDistanceParams(min_quality=1e-12))
    assert np.allclose(a.snr_db, ref.snr_db)  # no corner, in sight: plain LOS exponent
    pts = sinuous_cave.floor_point(np.arange(0.0, 580.0, 2.0)) + [0, 0, 0.15]
    b = log_distance(pts, sinuous_cave, params=p)
    assert (~b.los).any()


def test_make_link_model_and_bad_input():
    m = make_link_model("disk_los", range_m=10.0)
    assert m(_two(9.0), None).n_links == 1 and m(_two(11.0), None).n_links == 0
    lm = make_link_model("log_distance", sigma_db=0.0)
    assert lm(_two(10.0), None).n_links == 1
    with pytest.raises(ConfigError):
        make_link_model("smoke_signals")
    with pytest.raises(ConfigError):
        make_link_model("disk_los", colour="red")
    with pytest.raises(ConfigError):
        disk_los(_two(1.0), None, range_m=-1.0)
    with pytest.raises(ConfigError):
        disk_los(np.zeros((3, 2)), None)
    with pytest.raises(ConfigError, match="radio.alive"):
        disk_los(_two(1.0), None, alive=np.ones(3, bool))
    with pytest.raises(ConfigError):
        LogDistanceParams(nlos="magic")
    assert math.isinf(disk_los(_two(1.0), None).snr_db[0])
