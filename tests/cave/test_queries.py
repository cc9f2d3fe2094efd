"""Cave queries against brute-force references."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from caveswarm.cave import load_cave
from caveswarm.errors import ConfigError


def _random_points(cave, n, rng, spread=1.5):
    pts = np.concatenate([p.points for p in cave.passages])
    return pts[rng.choice(len(pts), n)] + rng.normal(0.0, spread, (n, 3))


def test_contains_matches_trimesh(rich_cave):
    rng = np.random.default_rng(1)
    q = _random_points(rich_cave, 2000, rng)
    ref = rich_cave.mesh.contains(q)
    assert (rich_cave.contains(q) == ref).mean() > 0.999


def test_clearance_matches_exact_signed_distance(rich_cave):
    rng = np.random.default_rng(2)
    q = _random_points(rich_cave, 400, rng, spread=0.8)
    ref = trimesh.proximity.signed_distance(rich_cave.mesh, q)
    np.testing.assert_allclose(rich_cave.clearance(q), ref, atol=1e-6)


def test_occluded_matches_brute_force(rich_cave):
    rng = np.random.default_rng(3)
    a = _random_points(rich_cave, 300, rng, spread=0.3)
    b = _random_points(rich_cave, 300, rng, spread=0.3)
    got = rich_cave.occluded(a, b)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    locs, ray, _ = rich_cave.mesh.ray.intersects_location(a, d / length[:, None])
    t = np.linalg.norm(locs - a[ray], axis=1)
    ref = np.zeros(len(a), dtype=bool)
    ref[ray[(t > 1e-4) & (t < length[ray] - 1e-4)]] = True
    assert (got == ref).mean() > 0.995
    assert got.any() and (~got).any()


def test_bend_blocks_line_of_sight(rich_cave):
    p = rich_cave.passages[0]
    heading = np.unwrap(np.arctan2(p.tangent[:, 1], p.tangent[:, 0]))
    i = int(np.argmax(np.abs(np.gradient(heading))))
    j = min(i + int(60 / 0.5), len(p.station_m) - 1)
    k = max(i - int(60 / 0.5), 0)
    assert rich_cave.occluded(p.points[[k]], p.points[[j]])[0]
    assert not rich_cave.occluded(p.points[[i]], p.points[[i + 4]])[0]


def test_boulder_blocks_a_floor_level_ray(rich_cave):
    b = rich_cave.boulders[np.argmax(rich_cave.boulders[:, 3])]
    x, y, z, r = b
    a = np.array([[x - 2 * r - 0.3, y, z + 0.3 * r]])
    c = np.array([[x + 2 * r + 0.3, y, z + 0.3 * r]])
    if rich_cave.contains(np.concatenate([a, c])).all():
        assert rich_cave.occluded(a, c)[0]
    floor = rich_cave.floor_z(np.array([[x, y]]))[0]
    assert floor == pytest.approx(z + r, abs=0.05 * r + 0.02)


def test_locate_recovers_station_and_offset(paper_cave):
    q = np.array([[10.0, 0.5, 1.0], [100.0, -1.2, 1.5], [240.0, 0.0, 2.0]])
    station, offset, passage = paper_cave.locate(q)
    np.testing.assert_allclose(station, [10.0, 100.0, 240.0], atol=1e-9)
    np.testing.assert_allclose(offset, [0.5, -1.2, 0.0], atol=1e-9)
    assert (passage == 0).all()


def test_floor_point_and_nan_off_cave(paper_cave):
    fp = paper_cave.floor_point([20.0, 30.0], offset_m=[0.0, 1.0])
    np.testing.assert_allclose(fp, [[20.0, 0.0, 0.0], [30.0, 1.0, 0.0]], atol=1e-6)
    assert np.isnan(paper_cave.floor_z(np.array([[50.0, 30.0]]))).all()


def test_centerline_graph(rich_cave):
    g = rich_cave.centerline
    import networkx as nx

    assert nx.is_connected(g)
    junctions = [n for n in g if g.degree(n) == 3]
    assert len(junctions) == len(rich_cave.passages) - 1
    for _, d in g.nodes(data=True):
        assert {"station_m", "pos", "width_m", "height_m", "passage"} <= set(d)
    assert rich_cave.footprint.area > 0.9 * 300 * 4


@pytest.mark.parametrize("suffix", [".glb", ".ply", ".obj", ".stl"])
def test_save_and_load_round_trip(tmp_path, rich_cave, suffix):
    path = rich_cave.save(tmp_path / f"cave{suffix}")
    back = load_cave(path)
    assert len(back.mesh.faces) == len(rich_cave.mesh.faces)
    assert back.mesh.volume == pytest.approx(rich_cave.mesh.volume, rel=1e-5)
    np.testing.assert_allclose(back.passages[0].points, rich_cave.passages[0].points)
    np.testing.assert_allclose(back.boulders, rich_cave.boulders)
    rng = np.random.default_rng(4)
    q = _random_points(rich_cave, 200, rng)
    assert (back.contains(q) == rich_cave.contains(q)).mean() > 0.99
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_capped_clearance_is_the_distance_or_the_cap(rich_cave):
    """`clearance(upto=)` (whose grid search looks only as far as the cap) gives the smaller
    of the distance and the cap, near walls and away from them; an infinite cap gives the
    uncapped answer bit for bit; bad caps and points raise."""
    rng = np.random.default_rng(8)
    q = _random_points(rich_cave, 300, rng, spread=1.0)
    ref = np.abs(trimesh.proximity.signed_distance(rich_cave.mesh, q))
    for cap in (rng.uniform(0.0, 2.0, len(q)), 0.3, np.inf):
        got = np.abs(rich_cave.clearance(q, upto=cap))
        np.testing.assert_allclose(got, np.minimum(ref, cap), atol=1e-6)
    np.testing.assert_array_equal(rich_cave.clearance(q, upto=np.inf), rich_cave.clearance(q))
    for bad in (-0.1, np.nan):
        with pytest.raises(ConfigError, match="clearance.upto"):
            rich_cave.clearance(q[:3], upto=bad)
    with pytest.raises(ConfigError, match="clearance.points"):
        rich_cave.clearance(np.array([[0.0, np.nan, 0.0]]))


def test_faces_up_table_matches_the_per_face_sign(rich_cave):
    up = rich_cave._faces_up
    assert up is not None and up.shape == (len(rich_cave.mesh.faces) + 1,) and not up[-1]
    from caveswarm.cave.cave import _UP
    np.testing.assert_array_equal(up[:-1], rich_cave.face_normals @ _UP > 0.0)
    face = np.array([-1, 0, len(up) - 2, -1])
    np.testing.assert_array_equal(rich_cave._seen_from_inside(face),
                                  [False, up[0], up[-2], False])


def test_nearest_sample_is_the_kd_trees_answer(rich_cave):
    """`_nearest_sample` (a compiled grid lookup; the tree for ties and stray points) gives
    the tree's index: near and far from the passages, on samples, at ties between two samples (the
    midpoints) and on cell corners, for every batch size; non-finite points still raise."""
    spts, _, _, tree = rich_cave._samples
    xy = spts[:, :2]
    rng = np.random.default_rng(11)
    i = rng.integers(0, len(xy) - 1, 300)
    q = np.concatenate([
        xy[rng.integers(0, len(xy), 600)] + rng.normal(0.0, 2.0, (600, 2)),
        rng.uniform(xy.min(axis=0) - 10.0, xy.max(axis=0) + 10.0, (300, 2)),
        xy[rng.integers(0, len(xy), 100)],
        0.5 * (xy[i] + xy[i + 1]),
        np.round(xy[rng.integers(0, len(xy), 200)] + rng.normal(0.0, 2.0, (200, 2))),
    ])
    ref = tree.query(q)[1]
    for n in (1, 5, 16, 40, 300):
        for lo in range(0, len(q) - n + 1, max(n, 97)):
            np.testing.assert_array_equal(rich_cave._nearest_sample(q[lo:lo + n]),
                                          ref[lo:lo + n])
    assert rich_cave._nearest_sample(np.zeros((0, 2))).shape == (0,)
    for n in (1, 20):
        bad = q[:n].copy()
        bad[-1, 0] = np.nan
        with pytest.raises(ValueError, match="must be finite"):
            rich_cave._nearest_sample(bad)
