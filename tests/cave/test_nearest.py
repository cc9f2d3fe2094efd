"""The compiled nearest-surface and nearest-sample searches (`cave.nearest`) against numpy."""

from __future__ import annotations

import numpy as np
import trimesh

from caveswarm.cave import cave as cave_mod
from caveswarm.cave import nearest


def _points_near(cave, n, rng, spread=1.0):
    pts = np.concatenate([p.points for p in cave.passages])
    return pts[rng.choice(len(pts), n)] + rng.normal(0.0, spread, (n, 3))


def _dist2_numpy(p, tri):
    """Squared distance from points p (N, 3) to triangles tri (N, 3, 3): trimesh's closest point."""
    q = trimesh.triangles.closest_point(tri, p)
    return ((p - q) ** 2).sum(axis=1)


def test_triangle_distance_matches_trimesh():
    rng = np.random.default_rng(0)
    tri = rng.normal(0.0, 1.0, (3000, 3, 3))
    p = rng.normal(0.0, 1.5, (3000, 3))
    got = np.array([nearest.triangle_dist2(*p[i], tri[i]) for i in range(len(p))])
    np.testing.assert_allclose(got, _dist2_numpy(p, tri), rtol=1e-9, atol=1e-12)
    bad = tri[0].copy()
    bad[1, 0] = np.nan
    assert nearest.triangle_dist2(0.0, 0.0, 0.0, bad) == np.inf


def test_face_grid_lists_every_face_in_the_cells_its_box_meets(rich_cave):
    s = rich_cave._surface
    tri, origin, dims = s["triangles"], s["origin"], s["dims"]
    h = cave_mod._FACE_CELL_M
    keys, starts, faces = nearest.face_grid(tri, origin, h, dims)
    lo = np.floor((tri.min(axis=1) - origin) / h).astype(np.int64)
    hi = np.floor((tri.max(axis=1) - origin) / h).astype(np.int64)
    rng = np.random.default_rng(1)
    for f in rng.choice(len(tri), 300, replace=False):
        ix, iy, iz = np.meshgrid(*(np.arange(lo[f, k], hi[f, k] + 1) for k in range(3)))
        want = np.sort(((ix * dims[1] + iy) * dims[2] + iz).ravel())
        listed = np.repeat(keys, np.diff(starts))[faces == f]
        np.testing.assert_array_equal(np.sort(listed), want)
    assert np.all(np.diff(keys) > 0) and starts[-1] == len(faces)


def test_grid_and_incident_distances_match_brute_force(rich_cave):
    s = rich_cave._surface
    tri = s["triangles"]
    rng = np.random.default_rng(2)
    p = _points_near(rich_cave, 40, rng)
    _, v = s["vertices"].query(p)
    inc = nearest.incident_dist2(p, v, s["inc_start"], s["inc"], tri)
    every = np.array([_dist2_numpy(np.repeat(p[i : i + 1], len(tri), 0), tri) for i in range(40)])
    faces_of_v = [np.flatnonzero((rich_cave.mesh.faces == vi).any(axis=1)) for vi in v]
    want_inc = np.array([every[i, f].min() for i, f in enumerate(faces_of_v)])
    np.testing.assert_allclose(inc, want_inc, rtol=1e-9, atol=1e-12)
    for best in (inc, np.full(40, 0.25)):  # the nearest-vertex bound, and a cap of 0.5 m
        got = nearest.grid_dist2(
            p, best, np.sqrt(best), s["origin"], cave_mod._FACE_CELL_M, s["dims"], s["keys"],
            s["starts"], s["faces"], tri, s["normal"], s["offset"],
        )  # fmt: skip
        np.testing.assert_allclose(got, np.minimum(best, every.min(axis=1)), rtol=1e-9, atol=1e-12)


def test_grid_nearest_is_the_nearest_sample(rich_cave):
    g = rich_cave._sample_grid
    spts = rich_cave._samples[0]
    rng = np.random.default_rng(3)
    xy = np.concatenate([_points_near(rich_cave, 2000, rng, 2.0)[:, :2], [[1e6, 1e6]]])
    k = nearest.grid_nearest(xy, g["origin"], cave_mod._GRID_CELL_M, g["shape"], g["ny"],
                               g["keys"], g["cand"], g["x"], g["y"])  # fmt: skip
    d2 = ((xy[:, None, :] - spts[None, :, :2]) ** 2).sum(axis=2)
    found = k >= 0
    assert found.mean() > 0.9 and k[-1] == -1  # off the grid: the caller asks the tree
    np.testing.assert_array_equal(d2[found, k[found]], d2[found].min(axis=1))
    # A unique nearest sample where the kernel answered (ties are left to the tree).
    assert np.all((d2[found] == d2[found].min(axis=1)[:, None]).sum(axis=1) == 1)
