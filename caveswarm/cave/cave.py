"""`Cave`: the free-space mesh of a generated cave, its passages, and fast vectorised queries.

Queries take and return numpy arrays; nothing here loops over points in Python. Distances are
in metres in the cave frame (origin at the foot of the skylight, z up).
"""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
import trimesh
from numba import njit
from scipy.spatial import cKDTree

from caveswarm import __version__
from caveswarm.cave.centerline import Passage
from caveswarm.cave.rays import RayCaster
from caveswarm.cave.spec import CaveSpec
from caveswarm.errors import CaveswarmError, ConfigError

MESH_FORMATS = (".glb", ".ply", ".obj", ".stl")
# A slightly tilted "up": a ray exactly along z would graze vertical walls and shared edges.
_UP = np.array([0.0123, 0.0371, 0.99923])
_UP /= np.linalg.norm(_UP)
# Centreline graph nodes are this far apart (metres); the passages keep the full resolution.
GRAPH_STEP_M = 5.0
# Points per block of a `clearance` query: bounds the temporaries of the big-face test.
_CLEARANCE_BLOCK = 4096
# The plan grid of nearest-sample candidates: cell size (m), how far it reaches beyond the
# samples (m, per axis; points further out go to the KD-tree), and the batch size from
# which a lookup in it beats the tree's wrapper.
_GRID_CELL_M = 1.0
_GRID_REACH_M = 4.0


@dataclass(eq=False)
class Cave:
    """A generated cave (see docs/cave_api.md for the full interface)."""

    spec: CaveSpec
    seed: int
    mesh: trimesh.Trimesh
    passages: list[Passage]
    boulders: np.ndarray
    base0: np.ndarray
    base1: np.ndarray
    rays: RayCaster = field(repr=False)

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def assemble(
        cls,
        spec: CaveSpec,
        seed: int,
        vertices: np.ndarray,
        faces: np.ndarray,
        passages: list[Passage],
        boulders: np.ndarray,
        ray_backend: str = "auto",
    ) -> Cave:
        mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
        clearance = spec.robot_clearance_m
        base1 = np.array([0.0, 0.0, spec.robot_radius_m])
        # Base 0 waits just inside the top rim of the shaft, in line of sight of the foot.
        base0 = np.array(
            [0.0, spec.skylight_radius_m - clearance, spec.skylight_depth_m - clearance]
        )
        return cls(
            spec,
            int(seed),
            mesh,
            passages,
            boulders,
            base0,
            base1,
            RayCaster(vertices, faces, ray_backend),
        )

    @cached_property
    def face_normals(self) -> np.ndarray:
        """Unit outward normals (F,3); kept here because trimesh re-hashes the mesh to validate
        its own cache on every access, which costs milliseconds on a large cave."""
        return np.asarray(self.mesh.face_normals)

    @property
    def ray_backend(self) -> str:
        return self.rays.backend

    # -- derived structures (built on first use, then kept) ---------------------------------
    @cached_property
    def _samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, cKDTree]:
        """All passage samples: points (S,3), passage id (S,), index within passage, 2D tree."""
        pts = np.concatenate([p.points for p in self.passages])
        pid = np.concatenate([np.full(len(p.station_m), k) for k, p in enumerate(self.passages)])
        idx = np.concatenate([np.arange(len(p.station_m)) for p in self.passages])
        return pts, pid, idx, cKDTree(pts[:, :2])

    @cached_property
    def _surface(self) -> dict[str, np.ndarray | cKDTree | float]:
        """Search structures for exact nearest-surface queries.

        Any upper bound d0 on the distance (the nearest vertex's, the faces around it, or the
        cap of a capped query) bounds the search: the closest point lies on a face whose
        centroid is within d0 plus that face's circumradius.
        Small faces are found with a KD-tree over their centroids; the few large ones (end
        caps, the shaft's lid, slivers of the unions) by a bounding-sphere test. Each face's
        plane (unit normal, offset; zero for degenerate faces) gives a cheap lower bound on
        the distance to it, which culls most candidates before the exact test.
        """
        tri = self.mesh.triangles
        centroid = tri.mean(axis=1)
        radius = np.linalg.norm(tri - centroid[:, None, :], axis=2).max(axis=1)
        # The 1 % largest faces go to the bounding-sphere test, so the ball around each point
        # (its distance bound plus the largest small-face radius) stays small.
        small = radius <= 1.05 * np.quantile(radius, 0.99)
        idx_small = np.flatnonzero(small)
        faces = self.mesh.faces
        order = np.argsort(faces.ravel(), kind="stable")
        counts = np.bincount(faces.ravel(), minlength=len(self.mesh.vertices))
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0.0)
        return {"vertices": cKDTree(self.mesh.vertices),
                "inc_start": np.concatenate([[0], np.cumsum(counts)]), "inc": order // 3,
                "centroids": cKDTree(centroid[idx_small]), "small": idx_small,
                "r_small": float(radius[idx_small].max(initial=0.0)),
                "big": np.flatnonzero(~small), "c_big": centroid[~small], "r_big": radius[~small],
                # (3, B): a gather of some big faces' centroids gives contiguous coordinates.
                "c_big_t": np.ascontiguousarray(centroid[~small].T),
                # The big faces by centroid x, for the window that `_near_big_faces` cuts.
                "big_by_x": np.argsort(centroid[~small, 0], kind="stable"),
                "big_x": np.sort(centroid[~small, 0]),
                "r_big_max": float(radius[~small].max(initial=0.0)),
                "normal": normal, "offset": np.einsum("ij,ij->i", normal, tri[:, 0]),
                # mesh.triangles re-validates trimesh's cache (tens of µs) on every access.
                "triangles": tri}

    @cached_property
    def centerline(self) -> nx.Graph:
        """Passage centrelines as a graph: nodes every ~5 m and at junctions (see module doc)."""
        g = nx.Graph()
        node_of: list[dict[int, int]] = []
        for k, p in enumerate(self.passages):
            n = len(p.station_m)
            stride = max(1, int(round(GRAPH_STEP_M / max(p.station_m[1] - p.station_m[0], 1e-9))))
            keep = set(range(0, n, stride)) | {n - 1}
            for q in self.passages:
                if q.parent == k and q.junction_station_m is not None:
                    keep.add(int(np.argmin(np.abs(p.station_m - q.junction_station_m))))
            ids = {}
            for i in sorted(keep):
                nid = g.number_of_nodes()
                ids[i] = nid
                g.add_node(
                    nid,
                    station_m=float(p.station_m[i]),
                    pos=p.points[i].copy(),
                    width_m=float(p.width_m[i]),
                    height_m=float(p.height_m[i]),
                    passage=k,
                )
            order = sorted(ids)
            for a, b in zip(order[:-1], order[1:], strict=True):
                g.add_edge(ids[a], ids[b], length_m=float(p.station_m[b] - p.station_m[a]))
            node_of.append(ids)
        for k, p in enumerate(self.passages):
            if p.parent is not None:
                parent = self.passages[p.parent]
                i = int(np.argmin(np.abs(parent.station_m - p.junction_station_m)))
                a, b = node_of[p.parent][i], node_of[k][0]
                g.add_edge(a, b, length_m=float(np.linalg.norm(parent.points[i] - p.points[0])))
        return g

    @cached_property
    def footprint(self) -> shapely.Polygon:
        """Plan outline of the passages at their widest level and the shaft (roughness ignored)."""
        parts = [
            shapely.LineString(p.floor[:, :2]).buffer(0.5 * float(p.width_m[0]), cap_style="flat")
            for p in self.passages
        ]
        parts.append(shapely.Point(0.0, 0.0).buffer(self.spec.skylight_radius_m, 32))
        out = shapely.union_all(parts)
        if out.geom_type != "Polygon":
            out = max(out.geoms, key=lambda g: g.area)
        return out

    # -- queries ----------------------------------------------------------------------------
    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where points lie in the free space (N,): the first surface hit along a ray is
        seen from inside (outward normals face along the ray)."""
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        _, face = self.rays.first_hit(pts, _rows(_UP, len(pts)))
        return self._seen_from_inside(face)

    def _seen_from_inside(self, face: np.ndarray) -> np.ndarray:
        """`contains` from the faces its _UP rays hit (-1: none, so outside)."""
        up = self._faces_up
        if up is not None:  # the usual case: one gather
            return up[face]
        hit = face >= 0
        out = np.zeros(len(face), dtype=bool)
        out[hit] = self.face_normals[face[hit]] @ _UP > 0.0
        return out

    @cached_property
    def _faces_up(self) -> np.ndarray | None:
        """(F + 1,) bool: the face's outward normal has a positive component along _UP (the
        last entry, False, is where index -1, no face, lands). Exact only if every normal is
        at least 1e-9 off the plane normal to _UP or exactly on it (degenerate faces): then
        the sign is the same however the dot product is rounded, so the same as when computed
        per query. Else None, and `_seen_from_inside` computes it per query."""
        dot = self.face_normals @ _UP
        if ((np.abs(dot) < 1e-9) & (dot != 0.0)).any():  # pragma: no cover - never seen
            return None
        return np.append(dot > 0.0, False)

    @cached_property
    def _sample_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Station (S,), tangent (S,3) and normal (S,3) of every passage sample, in the order
        of `_samples`, so `locate` needs no loop over passages."""
        return (np.concatenate([p.station_m for p in self.passages]),
                np.concatenate([p.tangent for p in self.passages]),
                np.concatenate([p.normal for p in self.passages]))

    @cached_property
    def _sample_grid(self) -> dict[str, np.ndarray]:
        """Plan grid for `_nearest_sample`: square cells of _GRID_CELL_M, covering every
        cell within _GRID_REACH_M (in cells, per axis) of a passage sample.

        Each covered cell lists every sample that can be the nearest to a point of it: if
        the cell's centre c (half-diagonal r) has its nearest sample at distance d, any point
        q of the cell has one within d + r, so its nearest lies within d + 2 r of c (the
        1e-6 m margin dwarfs rounding). Lists are padded to one width with the index S,
        whose coordinates are infinite, so a lookup is one gather.
        Keys: sorted cell numbers (ix * ny + iy); x, y: sample coordinates plus the pad.
        """
        spts, _, _, tree = self._samples
        xy = spts[:, :2]
        h = _GRID_CELL_M
        k = int(np.ceil(_GRID_REACH_M / h))
        origin = xy.min(axis=0) - (k + 1) * h
        ny = int((xy[:, 1].max() - origin[1]) // h) + k + 2
        cell = ((xy - origin) // h).astype(np.int64)
        step = np.arange(-k, k + 1)
        near_x = (cell[:, 0, None] + step).repeat(len(step), axis=1)
        near_y = np.tile(cell[:, 1, None] + step, len(step))
        keys = np.unique(near_x * ny + near_y)
        centre = origin + h * (np.stack([keys // ny, keys % ny], axis=1) + 0.5)
        d, _ = tree.query(centre)
        lists = tree.query_ball_point(centre, d + h * np.sqrt(2.0) + 1e-6)
        counts = np.fromiter(map(len, lists), np.int64, len(lists))
        cand = np.full((len(keys), counts.max()), len(xy), dtype=np.intp)
        cand[np.arange(counts.max()) < counts[:, None]] = np.fromiter(
            itertools.chain.from_iterable(lists), np.intp, counts.sum())
        return {"origin": origin, "shape": np.array([keys[-1] // ny + 1, ny]), "ny": ny,
                "keys": keys, "cand": cand, "x": np.append(xy[:, 0], np.inf),
                "y": np.append(xy[:, 1], np.inf)}

    def _nearest_sample(self, xy: np.ndarray) -> np.ndarray:
        """Index (N,) into `_samples` of the sample nearest in plan to each point of xy (N,2).

        The same as the KD-tree's answer, from the candidates of each point's `_sample_grid`
        cell (one compiled pass: the tree's wrapper alone costs more for a few points). It
        uses the tree's own squared distances, (x - X)^2 + (y - Y)^2 in that order, and
        leaves points off the grid, not finite, or tied between samples to the tree.
        """
        g = self._sample_grid
        k = _grid_nearest(np.ascontiguousarray(xy, np.float64), g["origin"], _GRID_CELL_M,
                          g["shape"], g["ny"], g["keys"], g["cand"], g["x"], g["y"])  # fmt: skip
        if k.size and int(k.min()) < 0:
            return self._samples[3].query(xy)[1]
        return k

    def locate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest passage, station (m) along it and signed lateral offset (m, left positive)."""
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        spts, pid, _, _ = self._samples
        station_m, tangent, normal = self._sample_frames
        k = self._nearest_sample(pts[:, :2])
        # (take: a row gather several times cheaper than fancy indexing for few rows)
        rel = pts - spts.take(k, axis=0)
        station = station_m[k] + np.einsum("ij,ij->i", rel, tangent.take(k, axis=0))
        offset = np.einsum("ij,ij->i", rel, normal.take(k, axis=0))
        return station, offset, pid[k]

    def _vertical(self, xy: np.ndarray, sign: float) -> np.ndarray:
        """Height of the first surface straight below (sign -1) or above (+1) plan points, cast
        from the nearest centreline sample's height; NaN where that origin is not in the cave
        or the ray escapes. The `contains` ray and the vertical one go in a single cast."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        n = len(xy)
        spts = self._samples[0]
        k = self._nearest_sample(xy)
        origin = np.concatenate([xy, spts[k, 2:3]], axis=1)
        dirs = np.empty((2 * n, 3))
        dirs[:n] = _UP
        dirs[n:] = (0.0, 0.0, sign)
        dist, face = self.rays.first_hit(np.concatenate([origin, origin]), dirs)
        inside = self._seen_from_inside(face[:n])
        dist = dist[n:]
        z = origin[:, 2] + sign * dist
        z[~inside | ~np.isfinite(dist)] = np.nan
        return z

    def floor_z(self, xy: np.ndarray) -> np.ndarray:
        """Height of the floor (boulders included) under plan points (N,2); NaN off the cave."""
        return self._vertical(xy, -1.0)

    def ceiling_z(self, xy: np.ndarray) -> np.ndarray:
        """Height of the ceiling (the lid, in the shaft) over plan points; NaN off the cave."""
        return self._vertical(xy, 1.0)

    def clearance(self, points: np.ndarray, upto: float | np.ndarray | None = None
                  ) -> np.ndarray:
        """Signed distance (m) to the nearest cave surface: positive inside the free space.

        Exact: point-to-triangle distances over every face that can hold the closest point
        (see `_surface`), not an approximation from nearby vertices. With `upto` (m, scalar or
        per point) distances beyond it come back as `upto`: enough to test a clearance, and
        much faster far from the walls.
        """
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        cap = None if upto is None else np.broadcast_to(np.asarray(upto, np.float64),
                                                        (len(pts),))
        if len(pts) <= _CLEARANCE_BLOCK:  # the usual case: a handful of points
            out = self._distance(pts, cap)
        else:
            out = np.empty(len(pts))
            for lo in range(0, len(pts), _CLEARANCE_BLOCK):
                sl = slice(lo, lo + _CLEARANCE_BLOCK)
                out[sl] = self._distance(pts[sl], None if cap is None else cap[sl])
        return np.where(self.contains(pts), out, -out)

    def _distance(self, p: np.ndarray, cap: np.ndarray | None) -> np.ndarray:
        """Unsigned distance to the surface, capped at `cap` (see `clearance` and `_surface`).

        The search ball has radius b + r_small around each point, b an upper bound on the
        distance: the cap, or without one the exact distance to the faces around the nearest
        vertex. Any such b gives the same answer,
        min(cap, nearest candidate), since every face within b of the point is a candidate;
        the plane test then drops candidates that cannot be the nearest.
        """
        s = self._surface
        if cap is None:  # tighten: a search ball of the vertex distance can be large
            _, v = s["vertices"].query(p)
            bound = self._incident_distance(p, v)
            best = np.full(len(p), np.inf)
            reach = bound
        else:  # the cap is the bound: a nearest-vertex query far from the walls costs more
            # than the few extra candidates it would save near them
            bound = cap
            best = cap ** 2
            reach = np.abs(cap)  # the answer is at most this
        lists = s["centroids"].query_ball_point(p, bound + s["r_small"] + 1e-9)
        counts = np.fromiter(map(len, lists), np.int64, len(lists))
        owner = np.repeat(np.arange(len(p)), counts)
        cand = s["small"][np.fromiter(itertools.chain.from_iterable(lists), np.int64,
                                      owner.size)]
        if s["big"].size:
            bi, bj = self._near_big_faces(p, bound)
            if bi.size:
                owner = np.concatenate([owner, bi])
                cand = np.concatenate([cand, s["big"][bj]])
        if owner.size:
            # No face is nearer than its plane: a face whose plane lies beyond `reach` cannot
            # change the answer. The slack (1e-9 m, relative far from the origin) covers the
            # rounding of both distances, so dropping it leaves the result bitwise the same.
            # (take: row gathers several times cheaper than fancy indexing)
            plane = np.abs(np.einsum("ij,ij->i", s["normal"].take(cand, axis=0),
                                     p.take(owner, axis=0)) - s["offset"][cand])
            a = np.abs(p)  # (its max over rows is exact whichever way it is taken)
            slack = 1e-9 * (1.0 + np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]))
            keep = plane <= (reach + slack)[owner]
            owner, cand = owner[keep], cand[keep]
        if owner.size:  # (else no face lies within reach: the cap is the answer)
            tri = s["triangles"].take(cand, axis=0)
            np.minimum.at(best, owner, _point_triangle_dist2(p.take(owner, axis=0), tri))
        return np.sqrt(best)

    def _near_big_faces(self, p: np.ndarray, bound: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point, big face) pairs (as indices into p and s["big"], point-major, faces in
        order) whose bounding sphere comes within bound + 1e-9 of the point.

        The sphere test runs only over the big faces whose centroid x lies within reach of the
        points' x: a sphere of radius r centred dx away in x is at least |dx| - r away, so no
        other face can pass it (the 1e-6 m margin dwarfs the rounding of the test). The pairs
        are those of the test over every big face, in the same order. NaN points or bounds
        pass no test (fmin/fmax skip them, so they leave the window of the others alone).
        """
        s = self._surface
        if not len(p):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        reach = np.fmax(np.fmax.reduce(bound), 0.0) + s["r_big_max"] + 1e-6
        x = p[:, 0]
        lo, hi = np.searchsorted(s["big_x"], (np.fmin.reduce(x) - reach, np.fmax.reduce(x) + reach))
        if lo >= hi:  # (NaN limits give an empty window too)
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        j = np.sort(s["big_by_x"][lo:hi])
        c = s["c_big_t"].take(j, axis=1)
        dx, dy, dz = p[:, 0:1] - c[0], p[:, 1:2] - c[1], p[:, 2:3] - c[2]
        # = np.linalg.norm(p[:, None] - c_big, axis=2) - r_big: the same sum ((x + y) + z,
        # the order np.add.reduce takes over an axis of 3), faster over separate coordinates.
        gap = np.sqrt(dx * dx + dy * dy + dz * dz) - s["r_big"][j]
        bi, k = np.nonzero(gap <= bound[:, None] + 1e-9)
        return bi, j[k]

    def _incident_distance(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Exact distance from each point to the faces around its nearest vertex: an upper
        bound on its distance to the surface, tight enough to keep the search small."""
        s = self._surface
        lo, hi = s["inc_start"][v], s["inc_start"][v + 1]
        n = hi - lo
        owner = np.repeat(np.arange(len(p)), n)
        pos = np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n)
        faces = s["inc"][np.repeat(lo, n) + pos]
        best = np.full(len(p), np.inf)
        tri = s["triangles"].take(faces, axis=0)
        np.minimum.at(best, owner, _point_triangle_dist2(p.take(owner, axis=0), tri))
        return np.sqrt(best)

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where the segment a->b is blocked by the cave (line of sight), (N,)."""
        return self.rays.occluded(a, b)

    def first_hit(
        self, origins: np.ndarray, directions: np.ndarray, max_dist_m: float | np.ndarray = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) and face of the first surface hit along unit directions (inf, -1: none)."""
        return self.rays.first_hit(origins, directions, max_dist_m)

    def floor_point(
        self, station_m: np.ndarray | float, passage: int = 0, offset_m: np.ndarray | float = 0.0
    ) -> np.ndarray:
        """Points (N,3) on the floor (boulders included) at stations and offsets of a passage."""
        if not 0 <= passage < len(self.passages):
            raise ConfigError("passage", passage, f"must be in [0, {len(self.passages) - 1}]")
        p = self.passages[passage]
        floor_x, floor_y = self._floor_xy[passage]
        s = np.atleast_1d(np.asarray(station_m, np.float64))
        off = np.asarray(offset_m, np.float64)
        off = np.full(s.shape, off) if off.ndim == 0 else np.broadcast_to(off, s.shape)
        x = np.interp(s, p.station_m, floor_x)
        y = np.interp(s, p.station_m, floor_y)
        i = np.minimum(np.searchsorted(p.station_m, s), len(p.station_m) - 1)
        # = np.stack([x, y], axis=1), minus its dispatch cost.
        xy = np.concatenate([x[:, None], y[:, None]], axis=1) + off[:, None] * p.normal[i, :2]
        return np.concatenate([xy, self.floor_z(xy)[:, None]], axis=1)

    @cached_property
    def _floor_xy(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Contiguous floor x and y of each passage: np.interp would copy the strided columns."""
        return [(np.ascontiguousarray(p.floor[:, 0]), np.ascontiguousarray(p.floor[:, 1]))
                for p in self.passages]

    # -- summary ----------------------------------------------------------------------------
    def summary(self) -> dict[str, float]:
        """Headline figures: passage lengths, volume, wall area, faces, minimum clearance."""
        pts = np.concatenate([p.points for p in self.passages])
        return {
            "main_length_m": self.passages[0].length_m,
            "total_passage_m": float(sum(p.length_m for p in self.passages)),
            "branches": len(self.passages) - 1,
            "boulders": len(self.boulders),
            "volume_m3": float(self.mesh.volume),
            "wall_area_m2": float(self.mesh.area),
            "faces": len(self.mesh.faces),
            "min_clearance_m": float(self.clearance(pts).min()),
        }

    # -- io ---------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the mesh (.glb .ply .obj .stl) and a `<path>.json` sidecar, atomically."""
        path = Path(path)
        if path.suffix.lower() not in MESH_FORMATS:
            raise ConfigError("output", str(path), f"mesh suffix must be one of {MESH_FORMATS}")
        sidecar = path.with_name(path.name + ".json")
        meta = {
            "caveswarm_version": __version__,
            "seed": self.seed,
            "spec": self.spec.to_dict(),
            "base0": self.base0.tolist(),
            "base1": self.base1.tolist(),
            "boulders": self.boulders.tolist(),
            "passages": [_passage_to_json(p) for p in self.passages],
        }
        _atomic_write(path, lambda f: self.mesh.export(f, file_type=path.suffix[1:].lower()))
        _atomic_write(sidecar, lambda f: f.write(json.dumps(meta).encode()))
        return path


def _passage_to_json(p: Passage) -> dict[str, object]:
    return {
        "station_m": p.station_m.tolist(),
        "floor": p.floor.tolist(),
        "points": p.points.tolist(),
        "tangent": p.tangent.tolist(),
        "normal": p.normal.tolist(),
        "width_m": p.width_m.tolist(),
        "height_m": p.height_m.tolist(),
        "parent": p.parent,
        "junction_station_m": p.junction_station_m,
    }


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ConfigError("output", str(path), f"cannot be written ({exc.strerror})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load_cave(path: str | os.PathLike, ray_backend: str = "auto") -> Cave:
    """Load a cave saved by `Cave.save` (mesh file plus its `.json` sidecar)."""
    path = Path(path)
    sidecar = path.with_name(path.name + ".json")
    if not path.is_file() or not sidecar.is_file():
        raise ConfigError("cave file", str(path), "needs the mesh file and its .json sidecar")
    try:
        meta = json.loads(sidecar.read_text())
        loaded = trimesh.load(path, force="mesh", process=False)
    except (ValueError, OSError) as exc:
        raise CaveswarmError(f"cannot read cave {path}: {exc}") from None
    spec = CaveSpec.from_dict(meta["spec"])
    passages = [
        Passage(
            **{k: (np.asarray(v, np.float64) if isinstance(v, list) else v) for k, v in d.items()}
        )
        for d in meta["passages"]
    ]
    cave = Cave.assemble(
        spec,
        meta["seed"],
        np.asarray(loaded.vertices, np.float64),
        np.asarray(loaded.faces, np.int64),
        passages,
        np.asarray(meta["boulders"], np.float64).reshape(-1, 4),
        ray_backend,
    )
    cave.base0 = np.asarray(meta["base0"], np.float64)
    cave.base1 = np.asarray(meta["base1"], np.float64)
    return cave


def _rows(v: np.ndarray, n: int) -> np.ndarray:
    """The vector v repeated as n rows (n, len(v)): cheaper than np.broadcast_to for small n."""
    return np.repeat(v[None, :], n, axis=0)


def _point_triangle_dist2(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Squared distance from points p (..., 3) to triangles tri (..., 3, 3), fully vectorised.

    Ericson, Real-Time Collision Detection (2005), 5.1.5: closest point on a triangle by
    Voronoi regions, written over arrays with masks instead of branches.
    """
    a, b, c = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("...i,...i", ab, ap)
    d2 = np.einsum("...i,...i", ac, ap)
    bp = p - b
    d3 = np.einsum("...i,...i", ab, bp)
    d4 = np.einsum("...i,...i", ac, bp)
    cp = p - c
    d5 = np.einsum("...i,...i", ab, cp)
    d6 = np.einsum("...i,...i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = vb / denom
        w = vc / denom
        closest = a + v[..., None] * ab + w[..., None] * ac  # interior
        # Edge regions.
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    on_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    closest = np.where(on_bc[..., None], b + t_bc[..., None] * (c - b), closest)
    closest = np.where(on_ac[..., None], a + t_ac[..., None] * ac, closest)
    closest = np.where(on_ab[..., None], a + t_ab[..., None] * ab, closest)
    # Vertex regions.
    at_a = (d1 <= 0) & (d2 <= 0)
    at_b = (d3 >= 0) & (d4 <= d3)
    at_c = (d6 >= 0) & (d5 <= d6)
    closest = np.where(at_c[..., None], c, closest)
    closest = np.where(at_b[..., None], b, closest)
    closest = np.where(at_a[..., None], a, closest)
    diff = p - closest
    out = np.einsum("...i,...i", diff, diff)
    return np.where(np.isfinite(out), out, np.inf)


@njit(cache=True, nogil=True, error_model="numpy")
def _grid_nearest(xy, origin, cell_m, shape, ny, keys, cand, x, y):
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
