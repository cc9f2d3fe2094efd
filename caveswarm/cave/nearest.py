"""Compiled nearest-neighbour searches of the cave's queries (`Cave.clearance`, `Cave.locate`).

- `triangle_dist2`: the exact squared distance from a point to a triangle (Ericson's Voronoi
  regions);
- `face_grid` / `grid_dist2`: a uniform grid listing every face in the cells its bounding box
  meets, and the nearest face to each point within a reach, culled by the faces' planes;
- `incident_dist2`: the distance to the faces around a vertex (the bound `grid_dist2` starts
  from);
- `grid_nearest`: the nearest centreline sample in plan from a grid of candidates.

Each has a numpy reference in tests/cave/test_kernels.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def dot3(ax, ay, az, bx, by, bz):
    """a . b of two vectors given by their components."""
    return ax * bx + ay * by + az * bz


@njit(cache=True, nogil=True, error_model="numpy")
def triangle_dist2(px, py, pz, t):
    """Squared distance from point p to triangle t (3, 3) (inf if not finite).

    Ericson, Real-Time Collision Detection (2005), 5.1.5: the closest point on a triangle
    by its Voronoi regions (vertex, edge, interior), tested in that order.
    """
    ax, ay, az = t[0, 0], t[0, 1], t[0, 2]
    bx, by, bz = t[1, 0], t[1, 1], t[1, 2]
    cx, cy, cz = t[2, 0], t[2, 1], t[2, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    d1 = dot3(abx, aby, abz, px - ax, py - ay, pz - az)
    d2 = dot3(acx, acy, acz, px - ax, py - ay, pz - az)
    d3 = dot3(abx, aby, abz, px - bx, py - by, pz - bz)
    d4 = dot3(acx, acy, acz, px - bx, py - by, pz - bz)
    d5 = dot3(abx, aby, abz, px - cx, py - cy, pz - cz)
    d6 = dot3(acx, acy, acz, px - cx, py - cy, pz - cz)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    if d1 <= 0 and d2 <= 0:
        qx, qy, qz = ax, ay, az
    elif d3 >= 0 and d4 <= d3:
        qx, qy, qz = bx, by, bz
    elif d6 >= 0 and d5 <= d6:
        qx, qy, qz = cx, cy, cz
    elif vc <= 0 and d1 >= 0 and d3 <= 0:
        s = d1 / (d1 - d3)
        qx, qy, qz = ax + s * abx, ay + s * aby, az + s * abz
    elif vb <= 0 and d2 >= 0 and d6 <= 0:
        s = d2 / (d2 - d6)
        qx, qy, qz = ax + s * acx, ay + s * acy, az + s * acz
    elif va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx, qy, qz = bx + s * (cx - bx), by + s * (cy - by), bz + s * (cz - bz)
    else:
        denom = va + vb + vc
        v = vb / denom
        w = vc / denom
        qx, qy, qz = ax + v * abx + w * acx, ay + v * aby + w * acy, az + v * abz + w * acz
    dx, dy, dz = px - qx, py - qy, pz - qz
    out = dot3(dx, dy, dz, dx, dy, dz)
    return out if np.isfinite(out) else np.inf


@njit(cache=True, nogil=True)
def face_grid(tri, origin, h, dims):
    """The `Cave._surface` grid: every face listed in each cell of side h (origin, dims
    cells per axis) that its bounding box meets. Returns the occupied cells' numbers
    (ix ny + iy) nz + iz, sorted, CSR starts, and the faces of each cell."""
    F = tri.shape[0]
    lo = np.empty((F, 3), np.int64)
    hi = np.empty((F, 3), np.int64)
    count = 0
    for f in range(F):
        for k in range(3):
            mn = min(tri[f, 0, k], min(tri[f, 1, k], tri[f, 2, k]))
            mx = max(tri[f, 0, k], max(tri[f, 1, k], tri[f, 2, k]))
            lo[f, k] = np.int64(np.floor((mn - origin[k]) / h))
            hi[f, k] = np.int64(np.floor((mx - origin[k]) / h))
        count += (hi[f, 0] - lo[f, 0] + 1) * (hi[f, 1] - lo[f, 1] + 1) * (hi[f, 2] - lo[f, 2] + 1)
    key = np.empty(count, np.int64)
    face = np.empty(count, np.int64)
    m = 0
    for f in range(F):
        for ix in range(lo[f, 0], hi[f, 0] + 1):
            for iy in range(lo[f, 1], hi[f, 1] + 1):
                for iz in range(lo[f, 2], hi[f, 2] + 1):
                    key[m] = (ix * dims[1] + iy) * dims[2] + iz
                    face[m] = f
                    m += 1
    order = np.argsort(key, kind="mergesort")
    key, face = key[order], face[order]
    first = np.ones(count, np.bool_)
    first[1:] = key[1:] != key[:-1]
    at = np.flatnonzero(first)
    starts = np.empty(at.size + 1, np.int64)
    starts[:-1] = at
    starts[-1] = count
    return key[at], starts, face


@njit(cache=True, nogil=True, error_model="numpy")
def grid_dist2(p, best, reach, origin, h, dims, keys, starts, faces, tri, normal, offset):
    """Squared distance (N,) from each point to the nearest face within `reach` of it, or
    `best` if that is less (the cap's square, or the distance bound's): the minimum over
    the faces listed in the grid cells the box [p - reach, p + reach] meets, which include
    every face within reach. A face whose plane lies beyond the best distance so far cannot
    be the nearest; the slack (1e-9 m, relative far from the origin) covers the rounding of
    both distances, so skipping those faces leaves the result bitwise the same."""
    n = p.shape[0]
    out = np.empty(n)
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for i in range(n):
        px, py, pz = p[i, 0], p[i, 1], p[i, 2]
        b2 = best[i]
        r = np.sqrt(b2)
        slack = 1e-9 * (1.0 + max(abs(px), max(abs(py), abs(pz))))
        for k in range(3):  # (an infinite reach spans the grid: the clamps keep it inside)
            lo[k] = np.int64(max(np.floor((p[i, k] - reach[i] - 1e-6 - origin[k]) / h), 0.0))
            hi[k] = np.int64(min(np.floor((p[i, k] + reach[i] + 1e-6 - origin[k]) / h),
                                 dims[k] - 1.0))  # fmt: skip
        for ix in range(lo[0], hi[0] + 1):
            for iy in range(lo[1], hi[1] + 1):
                column = (ix * dims[1] + iy) * dims[2]
                j = np.searchsorted(keys, column + lo[2])
                while j < keys.size and keys[j] <= column + hi[2]:
                    for e in range(starts[j], starts[j + 1]):
                        f = faces[e]
                        plane = abs(normal[f, 0] * px + normal[f, 1] * py + normal[f, 2] * pz
                                    - offset[f])  # fmt: skip
                        if plane > r + slack:
                            continue
                        d2 = triangle_dist2(px, py, pz, tri[f])
                        if d2 < b2:
                            b2 = d2
                            r = np.sqrt(b2)
                    j += 1
        out[i] = b2
    return out


@njit(cache=True, nogil=True)
def incident_dist2(p, v, inc_start, inc, tri):
    """Squared distance from each point to the faces around its nearest vertex v: an upper
    bound on its distance to the surface, tight enough to keep the search small."""
    out = np.full(p.shape[0], np.inf)
    for i in range(p.shape[0]):
        for e in range(inc_start[v[i]], inc_start[v[i] + 1]):
            out[i] = min(out[i], triangle_dist2(p[i, 0], p[i, 1], p[i, 2], tri[inc[e]]))
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def grid_nearest(xy, origin, cell_m, shape, ny, keys, cand, x, y):
    """`Cave._nearest_sample` by the `_sample_grid` candidates of each point's cell: the
    index of the nearest candidate, or -1 where the point is off the grid (or not finite)
    or two candidates tie (the caller asks the tree then)."""
    n = xy.shape[0]
    out = np.empty(n, np.int64)
    for i in range(n):
        fx = (xy[i, 0] - origin[0]) / cell_m
        fy = (xy[i, 1] - origin[1]) / cell_m
        if not (fx >= 0.0 and fx < shape[0] and fy >= 0.0 and fy < shape[1]):
            out[i] = -1
            continue
        key = np.int64(fx) * ny + np.int64(fy)
        pos = min(np.searchsorted(keys, key), keys.shape[0] - 1)
        if keys[pos] != key:
            out[i] = -1
            continue
        best = np.inf
        best_j = -1
        ties = 0
        for c in cand[pos]:
            dx = x[c] - xy[i, 0]
            dy = y[c] - xy[i, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, best_j, ties = d2, c, 0
            elif d2 == best:
                ties += 1
        out[i] = best_j if ties == 0 else -1
    return out
