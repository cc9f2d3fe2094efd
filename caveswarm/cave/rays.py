"""Ray and segment queries against a triangle mesh: embree when present, loudly slow otherwise.

trimesh falls back silently to a pure-Python intersector tens of thousands of times slower than
embree; a cave built that way would make every simulation crawl without saying why. So the
backend is chosen here, once, and a fallback always raises a `BackendWarning`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit

from caveswarm.errors import BackendWarning

try:  # embreex ships x86-64 wheels only
    from embreex import rtcore_scene as _rtcs
    from embreex.mesh_construction import TriangleMesh as _EmbreeTriangles
except ImportError:  # pragma: no cover - exercised only on machines without embreex
    _rtcs = None

# Rays start this far along their direction and stop this far short of their end, so a ray
# between two points on a wall does not report that wall (metres; embree works in float32).
EPS_M = 1e-4
_CHUNK = 1 << 20


def embree_available() -> bool:
    return _rtcs is not None


class RayCaster:
    """First-hit and occlusion queries over (N, 3) arrays of rays, in the mesh's coordinates."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, backend: str = "auto"):
        if backend not in ("auto", "embree", "trimesh"):
            raise ValueError(f"unknown ray backend {backend!r}")
        if backend == "auto":
            backend = "embree" if embree_available() else "trimesh"
        if backend == "embree" and not embree_available():
            raise ImportError("embreex is not installed; pip install embreex (x86-64 only)")
        self.backend = backend
        # Embree stores float32; shifting to the mesh centre keeps millimetre precision in long
        # caves (65 km away from the origin float32 steps are 4 mm).
        self._shift = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        if backend == "embree":
            self._scene = _rtcs.EmbreeScene()
            _EmbreeTriangles(
                self._scene,
                np.ascontiguousarray(vertices - self._shift, np.float32),
                np.ascontiguousarray(faces, np.int32),
            )
        else:
            warnings.warn(
                "embree (embreex) is not available: cave ray queries fall back to "
                "trimesh's pure-Python intersector, about 40,000 times slower. "
                "Install embreex on an x86-64 machine.",
                BackendWarning,
                stacklevel=3,
            )
            import trimesh
            from trimesh.ray.ray_triangle import RayMeshIntersector

            self._mesh = trimesh.Trimesh(vertices, faces, process=False)
            self._tri = RayMeshIntersector(self._mesh)

    def first_hit(
        self, origins: np.ndarray, directions: np.ndarray, max_dist_m: float | np.ndarray = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance to and index of the first face hit along unit `directions` (inf, -1: none)."""
        origins = np.asarray(origins, np.float64).reshape(-1, 3)
        directions = np.asarray(directions, np.float64).reshape(-1, 3)
        if self.backend != "embree":
            return self._first_hit_trimesh(origins, directions, max_dist_m)
        n = origins.shape[0]
        far = _tfar(max_dist_m, n)
        if n <= _CHUNK:  # the usual case: one embree call, no output buffers to fill
            return self._first_hit_embree(origins, directions, far)
        dist = np.empty(n)
        face = np.empty(n, np.int64)
        for sl in _chunks(n):
            # A single direction row serves every ray of the chunk (embree broadcasts it).
            d = directions if len(directions) == 1 else directions[sl]
            dist[sl], face[sl] = self._first_hit_embree(origins[sl], d, far[sl])
        return dist, face

    def _first_hit_embree(
        self, origins: np.ndarray, directions: np.ndarray, far: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """`first_hit` in one embree call (far: its float32 limits, from `_tfar`)."""
        res = self._scene.run(
            (origins - self._shift).astype(np.float32),
            np.ascontiguousarray(directions, np.float32),
            dists=far,
            output=1,
        )
        face = res["primID"].astype(np.int64)
        miss = face < 0
        dist = res["tfar"].astype(np.float64)
        dist[miss], face[miss] = np.inf, -1
        return dist, face

    def _first_hit_trimesh(
        self, origins: np.ndarray, directions: np.ndarray, max_dist_m: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        n = origins.shape[0]
        limit = np.broadcast_to(np.asarray(max_dist_m, np.float64), (n,))
        dist = np.full(n, np.inf)
        face = np.full(n, -1, np.int64)
        locs, ray_idx, tri_idx = self._tri.intersects_location(
            origins, directions, multiple_hits=True
        )
        if len(ray_idx):
            t = np.einsum("ij,ij->i", locs - origins[ray_idx], directions[ray_idx])
            order = np.lexsort((t, ray_idx))
            ray_idx, tri_idx, t = ray_idx[order], tri_idx[order], t[order]
            ok = t > 0
            ray_idx, tri_idx, t = ray_idx[ok], tri_idx[ok], t[ok]
            first = np.unique(ray_idx, return_index=True)[1]
            dist[ray_idx[first]] = t[first]
            face[ray_idx[first]] = tri_idx[first]
        miss = dist > limit
        dist[miss], face[miss] = np.inf, -1
        return dist, face

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where the open segment a->b crosses the mesh (N,). Zero-length: never."""
        a = np.asarray(a, np.float64).reshape(-1, 3)
        b = np.asarray(b, np.float64).reshape(-1, 3)
        if self.backend != "embree":
            return self._occluded_trimesh(a, b)
        o32, u32, far32, live = _segment_rays(a, b, self._shift, EPS_M)
        n_live = np.count_nonzero(live)
        if n_live < len(live):  # zero-length segments are never blocked: cast the others
            out = np.zeros(len(live), dtype=bool)
            if n_live:
                idx = np.flatnonzero(live)
                out[idx] = self._occluded_embree(o32[idx], u32[idx], far32[idx])
            return out
        return self._occluded_embree(o32, u32, far32)

    def _occluded_embree(self, o32: np.ndarray, u32: np.ndarray, far32: np.ndarray) -> np.ndarray:
        """Embree's occlusion answers for rays prepared by `_segment_rays`."""
        n = len(far32)
        if n <= _CHUNK:
            return self._scene.run(o32, u32, dists=far32, query="OCCLUDED") != -1
        out = np.empty(n, dtype=bool)
        for sl in _chunks(n):
            out[sl] = self._scene.run(o32[sl], u32[sl], dists=far32[sl], query="OCCLUDED") != -1
        return out

    def _occluded_trimesh(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """`occluded` by trimesh's intersector (the slow fallback), the same rays."""
        d = b - a
        length = np.linalg.norm(d, axis=1)
        out = np.zeros(len(a), dtype=bool)
        live = np.flatnonzero(length > 2.0 * EPS_M)
        if live.size:
            u = d[live] / length[live, None]
            far = length[live] - 2.0 * EPS_M
            out[live] = np.isfinite(self._first_hit_trimesh(a[live] + EPS_M * u, u, far)[0])
        return out


@njit(cache=True, nogil=True, error_model="numpy")
def _segment_rays(a, b, shift, eps):
    """Embree rays (float32) of segments a -> b (N, 3) in the mesh's shifted frame: origins
    ``eps`` along the segment, unit directions, far limits ``length - 2 eps``, and which
    segments are longer than 2 eps (only those are cast): with d = b - a, length = |d|,
    u = d / length, o = (a + eps u) - shift, far = length - 2 eps."""
    n = a.shape[0]
    o32 = np.empty((n, 3), np.float32)
    u32 = np.empty((n, 3), np.float32)
    far32 = np.empty(n, np.float32)
    live = np.empty(n, np.bool_)
    for i in range(n):
        dx = b[i, 0] - a[i, 0]
        dy = b[i, 1] - a[i, 1]
        dz = b[i, 2] - a[i, 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        live[i] = length > 2.0 * eps
        for k, dk in enumerate((dx, dy, dz)):
            u = dk / length
            u32[i, k] = u
            o32[i, k] = (eps * u + a[i, k]) - shift[k]
        far32[i] = length - 2.0 * eps
    return o32, u32, far32, live


def _tfar(max_dist_m: float | np.ndarray, n: int) -> np.ndarray:
    """Embree's per-ray far limit (float32, (n,)): the limit, or 1e30 where it is infinite."""
    if isinstance(max_dist_m, float | int):  # the usual case (np.float64 too): no broadcast
        lim = float(max_dist_m)
        return np.full(n, lim if math.isfinite(lim) else 1e30, np.float32)
    limit = np.broadcast_to(np.asarray(max_dist_m, np.float64), (n,))
    return np.where(np.isfinite(limit), limit, 1e30).astype(np.float32)


def _chunks(n: int):
    """Slices of at most _CHUNK rays covering range(n): bounds embree's temporary buffers."""
    return (slice(lo, lo + _CHUNK) for lo in range(0, n, _CHUNK))
