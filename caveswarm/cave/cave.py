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
from scipy.spatial import cKDTree

from caveswarm import __version__
from caveswarm.atomic import atomic_write
from caveswarm.cave.centerline import Passage
from caveswarm.cave.nearest import face_grid, grid_dist2, grid_nearest, incident_dist2
from caveswarm.cave.rays import RayCaster
from caveswarm.cave.spec import CaveSpec
from caveswarm.errors import CaveswarmError, ConfigError

MESH_FORMATS = (".glb", ".ply", ".obj", ".stl")
# A slightly tilted "up": a ray exactly along z would graze vertical walls and shared edges.
_UP = np.array([0.0123, 0.0371, 0.99923])
_UP /= np.linalg.norm(_UP)
# Centreline graph nodes are this far apart (metres); the passages keep the full resolution.
GRAPH_STEP_M = 5.0
# The plan grid of nearest-sample candidates: cell size (m) and how far it reaches beyond the
# samples (m, per axis; points further out go to the KD-tree).
_GRID_CELL_M = 1.0
_GRID_REACH_M = 4.0
# Side (m) of the cells of the face grid that nearest-surface queries search (`Cave._surface`).
_FACE_CELL_M = 0.5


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

        A uniform grid of _FACE_CELL_M cells lists every face whose bounding box meets the
        cell (sorted cell numbers `keys`, CSR `starts` into `faces`): the faces within a
        distance b of a point are all listed in the cells that the box [p - b, p + b] meets.
        b is the cap of a capped query, or the exact distance to the faces around the
        nearest vertex (`vertices`, incidence `inc_start`/`inc`). Each face's plane (unit
        normal, offset; zero for degenerate faces) gives a cheap lower bound on the distance
        to it, which culls most candidates before the exact test.
        """
        tri = np.ascontiguousarray(self.mesh.triangles)
        faces = self.mesh.faces
        order = np.argsort(faces.ravel(), kind="stable")
        counts = np.bincount(faces.ravel(), minlength=len(self.mesh.vertices))
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0.0)
        h = _FACE_CELL_M
        origin = tri.reshape(-1, 3).min(axis=0) - h
        dims = np.floor((tri.reshape(-1, 3).max(axis=0) + h - origin) / h).astype(np.int64) + 1
        keys, starts, cell_faces = face_grid(tri, origin, h, dims)
        return {"vertices": cKDTree(self.mesh.vertices),
                "inc_start": np.concatenate([[0], np.cumsum(counts)]), "inc": order // 3,
                "origin": origin, "dims": dims, "keys": keys, "starts": starts,
                "faces": cell_faces, "normal": normal,
                "offset": np.einsum("ij,ij->i", normal, tri[:, 0]),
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
        _, face = self.rays.first_hit(pts, np.tile(_UP, (len(pts), 1)))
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
        k = grid_nearest(np.ascontiguousarray(xy, np.float64), g["origin"], _GRID_CELL_M,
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
        rel = pts - spts[k]
        station = station_m[k] + np.einsum("ij,ij->i", rel, tangent[k])
        offset = np.einsum("ij,ij->i", rel, normal[k])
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
        (see `_surface`), not an approximation from nearby vertices. With `upto` (m, >= 0,
        scalar or per point) distances beyond it come back as `upto`: enough to test a
        clearance, and much faster far from the walls.
        """
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        if np.count_nonzero(np.isfinite(pts)) < pts.size:
            raise ConfigError("clearance.points", "non-finite", "all coordinates must be finite")
        s = self._surface
        if upto is None:  # the bound: the exact distance to the faces around the nearest vertex
            _, v = s["vertices"].query(pts)
            best = incident_dist2(pts, v, s["inc_start"], s["inc"], s["triangles"])
            reach = np.sqrt(best)
        else:
            cap = np.broadcast_to(np.asarray(upto, np.float64), (len(pts),))
            if np.count_nonzero(cap >= 0.0) < cap.size:
                raise ConfigError("clearance.upto", upto, "must be >= 0 m (and not NaN)")
            best = cap * cap
            reach = cap
        out = np.sqrt(grid_dist2(
            pts, np.ascontiguousarray(best), np.ascontiguousarray(reach), s["origin"],
            _FACE_CELL_M, s["dims"], s["keys"], s["starts"], s["faces"], s["triangles"],
            s["normal"], s["offset"],
        ))  # fmt: skip
        return np.where(self.contains(pts), out, -out)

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
        xy = np.stack([x, y], axis=1) + off[:, None] * p.normal[i, :2]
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
        fmt = path.suffix[1:].lower()
        atomic_write(path, lambda f: self.mesh.export(f, file_type=fmt), mode="wb")
        atomic_write(sidecar, lambda f: f.write(json.dumps(meta).encode()), mode="wb")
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


def load_cave(path: str | os.PathLike, ray_backend: str = "auto") -> Cave:
    """Load a cave saved by `Cave.save` (mesh file plus its `.json` sidecar)."""
    path = Path(path)
    if not path.name or not path.is_file():
        raise ConfigError("cave file", str(path), "needs the mesh file and its .json sidecar")
    sidecar = path.with_name(path.name + ".json")
    if not sidecar.is_file():
        raise ConfigError("cave file", str(path), "needs the mesh file and its .json sidecar")
    try:
        meta = json.loads(sidecar.read_bytes().decode("utf-8-sig"))
        loaded = trimesh.load(path, force="mesh", process=False)
        spec = CaveSpec.from_dict(meta["spec"])
        passages = [
            Passage(
                **{k: (np.asarray(v, np.float64) if isinstance(v, list) else v)
                   for k, v in d.items()}  # fmt: skip
            )
            for d in meta["passages"]
        ]
    except (ValueError, OSError, KeyError, TypeError, AttributeError) as exc:
        # ValueError covers bad JSON and UTF-8; the rest a sidecar not written by `Cave.save`.
        raise CaveswarmError(f"cannot read cave {path}: {type(exc).__name__}: {exc}") from None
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
