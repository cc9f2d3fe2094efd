"""Per-face coverage map of a cave's wall surface: what has been imaged, how well, when, by whom.

For every face of `cave.mesh` the map keeps the best resolution (mm^2 per pixel, the paper's
"mm/pixel") at which some part of it has been seen, the time of that image and the robot that
took it. A face is seen by an image when it is inside the image frame, faces the camera, is not
occluded (embree rays) and its resolution passes the criterion:

- ``range``: the paper's criterion. The resolution of a point at distance rho is eq. 6 at
  D = rho (the camera range of Table 4 read as a distance from the camera).
- ``footprint``: the true area of one pixel's footprint on the face at that point, with the
  angle off the optical axis and the incidence on the face (`CameraModel.footprint_mm2_per_px`).

Images taken in flight are blurred: the resolution of a frame is multiplied by
`CameraModel.blur_factor` (speed across the ray and turret rotation against exposure).

How a capture is computed (numpy over all robots, images and faces of the call at once; blocks
of 4096 pairs keep the temporaries in cache):
1. (robot, face) pairs within reach by a dual KD-tree on face centroids (scipy); the few faces
   wider than 1 m (end caps, the shaft lid) are checked against every camera directly;
2. facing the camera: dot(normal, centroid - camera) > 0 (normals point into the rock);
3. pairs that cannot improve the map are dropped before any per-view work: a lower bound on the
   value in any image from the range and the plane distance (`_value_floor`), and for the range
   criterion the exact one, eq. 6 at the nearest sample (places are re-imaged often);
4. which images may contain the face: its bounding sphere against the four side planes of each
   image frustum (matrix products over all pairs and views);
5. for each (face, image) left, the resolution at the centroid and three points 95 % of the way
   to the vertices that lie inside the frame (footprint criterion: also the edge midpoints and
   the points where the face's edges cross the frame); the face's value in that image is the
   best of them (the nearest part of the face seen: a per-pixel camera keeps its best pixel);
6. only pairs that would improve the map are ray-tested: an embree segment query from the camera
   to the centroid, and for the blocked ones to three points inset towards the vertices;
   visible if any is clear;
7. best value per face over robots and images (sort by face, then value); the map only improves.

Checked against a per-pixel ray cast (`coverage_reference.reference_coverage`) in tests/mapping
(slow test). The value of a point or face in an image is `image_values.ImageValues`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from caveswarm.errors import ConfigError
from caveswarm.mapping.camera import CameraModel, SphereXRig, ViewSet
from caveswarm.mapping.image_values import (
    FRAME_INSET,
    ImageValues,
    ViewFrames,
    frustum_candidates,
    unyaw,
)

if TYPE_CHECKING:
    from caveswarm.cave import Cave

FloatArray = NDArray[np.float64]
CRITERIA = ("range", "footprint")

# Occlusion rays stop this far short of the face (m), so that the face itself, or a neighbour at
# a grazing angle, is not reported as the blocker (embree works in float32).
_SHORTEN_M = 3e-3
# Inset of the three extra occlusion targets, as a fraction of the way from centroid to vertex.
_INSET = 0.75
# Pairs per block in `capture`.
_BLOCK = 4096
# Faces with a circumradius above this (m) are handled outside the KD-tree.
_BIG_FACE_M = 1.0
# A face must cover at least this many pixels' solid angle in the image to be seen.
_MIN_PIXELS = 0.2
# The longest edge a face may have, as a fraction of the camera range at the map's coarsest
# resolution: a face is the map's unit, credited whole from its best part, so coarser faces make
# a map that is not one (docs/model/mapping.md, "Mesh resolution", for how it was chosen).
MAX_EDGE_OF_RANGE = 0.5


@dataclass(frozen=True)
class CaptureResult:
    """What one `capture` call did.

    n_images: images taken (robots x views); n_pairs: (robot, face) pairs within range and
    facing the camera; improved: faces whose best resolution improved (indices); data_bytes:
    compressed image data produced per robot (N,), bytes, for the radio layer.
    """

    n_images: int
    n_pairs: int
    improved: NDArray[np.int64]
    data_bytes: FloatArray


class CoverageMap:
    """Best resolution, time and robot for every face of a cave (structure of arrays).

    Attributes (F = number of faces): ``best_res_mm2_per_px (F,)`` (inf where never seen within
    ``max_res_mm2_per_px``), ``t_s (F,)`` (time of the image that gave it, NaN never),
    ``robot (F,)`` (id of the robot, -1 never), ``area_m2 (F,)``; ``max_edge_m``, the longest
    face edge the map accepts (`face_edge_limit_m`; a coarser mesh raises `ConfigError`).
    """

    def __init__(
        self,
        cave: Cave,
        rig: SphereXRig | None = None,
        criterion: str = "range",
        max_res_mm2_per_px: float = 80.0,
    ) -> None:
        if criterion not in CRITERIA:
            raise ConfigError("coverage.criterion", criterion, f"must be one of {CRITERIA}")
        if not max_res_mm2_per_px > 0.0:
            raise ConfigError("coverage.max_res_mm2_per_px", max_res_mm2_per_px, "must be > 0")
        self.cave = cave
        self.rig = rig or SphereXRig()
        self.criterion = criterion
        self.max_res_mm2_per_px = float(max_res_mm2_per_px)
        mesh = cave.mesh
        self.triangles: FloatArray = np.asarray(mesh.triangles, dtype=np.float64)
        self.max_edge_m = face_edge_limit_m(self.rig.camera, self.max_res_mm2_per_px)
        _check_face_size(self.triangles, self.max_edge_m, self.max_res_mm2_per_px)
        self.centroids: FloatArray = self.triangles.mean(axis=1)
        self.normals: FloatArray = np.asarray(mesh.face_normals, dtype=np.float64)
        self.area_m2: FloatArray = np.asarray(mesh.area_faces, dtype=np.float64)
        self.circumradius_m: FloatArray = np.linalg.norm(
            self.triangles - self.centroids[:, None, :], axis=2
        ).max(axis=1)
        # A few faces (end caps, the shaft lid) are metres across; they would inflate the KD-tree
        # query radius for every face, so they are tested against every camera directly.
        small = self.circumradius_m <= _BIG_FACE_M
        self._small_faces = np.flatnonzero(small)
        self._big_faces = np.flatnonzero(~small)
        self.tree = cKDTree(self.centroids[self._small_faces])
        n = len(self.centroids)
        self.best_res_mm2_per_px: FloatArray = np.full(n, np.inf)
        self.t_s: FloatArray = np.full(n, np.nan)
        self.robot: NDArray[np.int64] = np.full(n, -1, dtype=np.int64)
        self._wall: tuple[FloatArray, FloatArray, NDArray[np.int64], FloatArray] | None = None
        self._panorama: tuple[SphereXRig, ViewSet, ViewFrames] | None = None
        self._image_values = ImageValues(
            self.rig.camera, criterion, self.max_res_mm2_per_px, self.rig.exposure_s
        )

    def reset(self) -> None:
        """Forget everything seen (a fresh map over the same cave)."""
        self.best_res_mm2_per_px[:] = np.inf
        self.t_s[:] = np.nan
        self.robot[:] = -1

    # --- capture -------------------------------------------------------------------------------
    @property
    def n_faces(self) -> int:
        """Faces of the mesh."""
        return int(self.best_res_mm2_per_px.shape[0])

    @property
    def range_m(self) -> float:
        """Largest camera-to-point distance that can pass the criterion, m."""
        cam = self.rig.camera
        rng = float(cam.range_m(self.max_res_mm2_per_px))
        if self.criterion == "footprint":
            cos_corner = 1.0 / math.sqrt(1.0 + cam.tan_half_h**2 + cam.tan_half_v**2)
            rng /= cos_corner**1.5
        return rng

    @cached_property
    def query_radius_m(self) -> float:
        """Largest camera-to-centroid distance at which a face can still pass the criterion, m.

        Range: the camera range of eq. 6 at max_res. Footprint: off-axis pixels subtend less
        (cos^3 phi), so at the frame corner a wall square to the ray passes up to
        range / cos(phi_corner)^1.5. Plus the largest circumradius of the faces in the KD-tree.
        """
        r_small = self.circumradius_m[self._small_faces]
        return self.range_m + (float(r_small.max()) if r_small.size else 0.0)

    def capture(
        self,
        positions: ArrayLike,
        yaw_rad: ArrayLike = 0.0,
        *,
        views: ViewSet | None = None,
        t_s: ArrayLike = 0.0,
        robot_ids: ArrayLike | None = None,
        velocities_m_s: ArrayLike | None = None,
    ) -> CaptureResult:
        """Update the map with the images of N robots in one call.

        positions (N, 3) m: camera centres (robot centres); yaw_rad (N,) robot headings;
        views: the images each robot takes, relative to its yaw (default: a full panorama of the
        rig, `SphereXRig.panorama`); t_s (N,) start time of each robot's set of images, s (image
        times add `views.t_offset_s`); robot_ids (N,) default 0..N-1; velocities_m_s (N, 3) for
        images taken in flight (motion blur), default at rest.
        """
        pos = np.atleast_2d(np.asarray(positions, dtype=np.float64))
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ConfigError("positions", pos.shape, "must be an (N, 3) array of metres")
        n = pos.shape[0]
        yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (n,))
        t0 = np.broadcast_to(np.asarray(t_s, dtype=np.float64), (n,))
        rid = (
            np.arange(n, dtype=np.int64)
            if robot_ids is None
            else np.broadcast_to(np.asarray(robot_ids, dtype=np.int64), (n,))
        )
        vel = (
            np.zeros((n, 3))
            if velocities_m_s is None
            else np.broadcast_to(np.asarray(velocities_m_s, dtype=np.float64), (n, 3))
        )
        vs, frames = self._views(views)
        data = np.full(n, len(vs) * self.rig.image_bytes())
        empty = np.zeros(0, dtype=np.int64)
        if n == 0 or len(vs) == 0:
            return CaptureResult(0, 0, empty, data)

        pr, pf = self._pairs_in_range(pos)
        # Facing the camera: normals point out of free space, so a visible face has
        # dot(n, centroid - camera) > 0. And big enough in the image to be resolved at all: its
        # projected solid angle, area cos(incidence) / rho^2, at least _MIN_PIXELS pixels'
        # (an edge-on face would otherwise count as mapped from a fraction of a pixel).
        dw = self.centroids[pf] - pos[pr]
        facing = np.einsum("ij,ij->i", self.normals[pf], dw)
        rho = np.sqrt(np.einsum("ij,ij->i", dw, dw))
        px_sr = self.rig.camera.sensor_area_ratio / self.rig.camera.n_px
        front = (facing > 0.0) & (facing * self.area_m2[pf] >= _MIN_PIXELS * px_sr * rho**3)
        n_pairs = int(np.count_nonzero(front))
        if n_pairs == 0:
            return CaptureResult(n * len(vs), 0, empty, data)
        # Pairs whose best possible value cannot beat the map are dropped before any per-view
        # work (a team re-images places often). Dropping keeps the order of the others, which
        # breaks ties between robots below.
        floor = self._image_values.floor(rho, facing, self.circumradius_m[pf])
        keep = front & (floor <= self.max_res_mm2_per_px) & (floor < self.best_res_mm2_per_px[pf])
        pr, pf = pr[keep], pf[keep]

        # Work in each robot's own frame (yaw removed) so that every robot shares the views' R.
        cy, sy = np.cos(yaw)[pr], np.sin(yaw)[pr]
        parts = [(empty, empty, np.zeros(0))]
        # Blocks of pairs keep the (pairs x samples x views) temporaries in cache.
        for lo in range(0, pr.size, _BLOCK):
            sl = slice(lo, lo + _BLOCK)
            p_idx, k_best, v_best = self._best_image(
                pr[sl], pf[sl], cy[sl], sy[sl], pos, vel, frames, vs
            )
            parts.append((p_idx + lo, k_best, v_best))
        p_idx = np.concatenate([q[0] for q in parts])
        k_best = np.concatenate([q[1] for q in parts])
        v_best = np.concatenate([q[2] for q in parts])
        if p_idx.size == 0:  # nothing to improve (a place imaged before): no rays to cast
            return CaptureResult(n * len(vs), n_pairs, empty, data)
        vis = self._visible(pos[pr[p_idx]], pf[p_idx])
        p_idx, k_best, v_best = p_idx[vis], k_best[vis], v_best[vis]

        # Best over robots and images per face: sort by (face, value), keep the first.
        faces = pf[p_idx]
        order = np.lexsort((v_best, faces))
        faces, p_idx, k_best, v_best = faces[order], p_idx[order], k_best[order], v_best[order]
        first = _firsts(faces)
        faces_w, p_w, k_w, v_w = faces[first], p_idx[first], k_best[first], v_best[first]
        self.best_res_mm2_per_px[faces_w] = v_w
        self.t_s[faces_w] = t0[pr[p_w]] + vs.t_offset_s[k_w]
        self.robot[faces_w] = rid[pr[p_w]]
        return CaptureResult(
            n_images=n * len(vs), n_pairs=n_pairs, improved=faces_w, data_bytes=data
        )

    def _views(self, views: ViewSet | None) -> tuple[ViewSet, ViewFrames]:
        """The views of a capture and their frames.

        The default panorama is built once per rig (a frozen dataclass; a new rig rebuilds it).
        """
        if views is not None:
            return views, ViewFrames.of(views, self.rig.camera)
        if self._panorama is None or self._panorama[0] is not self.rig:
            vs = self.rig.panorama()
            self._panorama = (self.rig, vs, ViewFrames.of(vs, self.rig.camera))
        return self._panorama[1], self._panorama[2]

    def _best_image(
        self,
        pr: NDArray[np.int64],
        pf: NDArray[np.int64],
        cy: FloatArray,
        sy: FloatArray,
        pos: FloatArray,
        vel: FloatArray,
        frames: ViewFrames,
        vs: ViewSet,
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
        """For a block of pairs: (pair, best image, its value) where the value could improve.

        The best image of a pair is the first of the images with the smallest value.
        """
        rel = self._samples(pr, pf, pos, cy, sy)  # (P, Q, 3), robot frame
        rho = np.sqrt(np.einsum("smi,smi->sm", rel, rel))
        best_now = self.best_res_mm2_per_px[pf]
        rows = np.arange(pf.size)
        if self.criterion == "range":
            # Exact floor: the value is eq. 6 at the nearest sample in the frame, times blur >= 1.
            floor = self.rig.camera.res_mm2_per_px(rho.min(axis=1))
            rows = np.flatnonzero((floor <= self.max_res_mm2_per_px) & (floor < best_now))
            rel, rho, pr, pf, cy, sy = rel[rows], rho[rows], pr[rows], pf[rows], cy[rows], sy[rows]
            best_now = best_now[rows]
            if rows.size == 0:
                return rows, rows, np.zeros(0)
        cand = frustum_candidates(
            np.ascontiguousarray(rel[:, 0]), self.circumradius_m[pf], frames.planes
        )
        nrm = unyaw(self.normals[pf], cy, sy)
        v = unyaw(vel[pr], cy, sy)
        value = self._image_values.in_images(rel, rho, nrm, v, cand, frames, vs)  # (P, K)
        k_best = np.argmin(value, axis=1)  # the first of equal values, as a stable sort
        v_best = np.take_along_axis(value, k_best[:, None], axis=1)[:, 0]
        # Only pairs that improve the map need an occlusion ray (the map only improves).
        ok = np.flatnonzero(np.isfinite(v_best) & (v_best < best_now))
        return rows[ok], k_best[ok], v_best[ok]

    def capture_in_flight(
        self,
        positions: ArrayLike,
        velocities_m_s: ArrayLike,
        t_s: ArrayLike,
        robot_ids: ArrayLike,
        yaw_rad: ArrayLike = 0.0,
        turret_heading_rad: ArrayLike = 0.0,
    ) -> tuple[CaptureResult, CaptureResult]:
        """Frames taken during hops: row i is one instant of one robot (M rows).

        The turret camera looks along yaw + turret heading of each row, the top camera along the
        yaw; both are blurred by the row's velocity (and the turret's turning unless the rig
        stops to shoot). Returns the results of the turret and top images.
        """
        yaw = np.asarray(yaw_rad, dtype=np.float64)
        turret = self.capture(
            positions,
            yaw + np.asarray(turret_heading_rad, dtype=np.float64),
            views=self.rig.snapshot(0.0, top=False),
            t_s=t_s,
            robot_ids=robot_ids,
            velocities_m_s=velocities_m_s,
        )
        top_views = self.rig.panorama()
        top_sel = top_views.kind == 0
        top = ViewSet(
            top_views.heading_rad[top_sel],
            top_views.elevation_rad[top_sel],
            top_views.t_offset_s[top_sel],
            top_views.angular_rate_rad_s[top_sel],
            top_views.kind[top_sel],
            0.0,
        )
        top_res = self.capture(
            positions, yaw, views=top, t_s=t_s, robot_ids=robot_ids, velocities_m_s=velocities_m_s
        )
        return turret, top_res

    # --- internals -----------------------------------------------------------------------------
    def _pairs_in_range(self, pos: FloatArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(robot, face) pairs with the face centroid within the query radius (dual KD-tree)."""
        hits = cKDTree(pos).sparse_distance_matrix(
            self.tree, self.query_radius_m, output_type="ndarray"
        )
        pr = hits["i"].astype(np.int64)
        pf = self._small_faces[hits["j"]]
        if self._big_faces.size:
            big = self._big_faces
            centroids, reach = self._big_reach
            dist = np.linalg.norm(pos[:, None, :] - centroids[None, :, :], axis=2)
            bi, bj = np.nonzero(dist <= reach[None, :])
            pr, pf = np.concatenate([pr, bi]), np.concatenate([pf, big[bj]])
        return pr, pf

    @cached_property
    def _big_reach(self) -> tuple[FloatArray, FloatArray]:
        """Centroids (B, 3) of the faces outside the KD-tree and their reach (B,), m: the
        camera range plus the face's circumradius (like `query_radius_m`, fixed at first use)."""
        big = self._big_faces
        return self.centroids[big], self.range_m + self.circumradius_m[big]

    def _samples(
        self,
        pr: NDArray[np.int64],
        pf: NDArray[np.int64],
        pos: FloatArray,
        cy: FloatArray,
        sy: FloatArray,
    ) -> FloatArray:
        """Sample points of face pf seen from robot pr, camera-relative, robot frame (P, Q, 3).

        The centroid first, then three points 95 % of the way to the vertices; for the
        footprint criterion also the points 95 % of the way to the edge midpoints (the
        footprint varies across a face with the incidence).
        """
        ctr = self.centroids[pf][:, None, :]
        tri = self.triangles[pf]
        if self.criterion == "footprint":
            tri = np.concatenate([tri, 0.5 * (tri + np.roll(tri, 1, axis=1))], axis=1)
        pts = np.concatenate([ctr, ctr + FRAME_INSET * (tri - ctr)], axis=1)
        return unyaw(pts - pos[pr][:, None, :], cy[:, None], sy[:, None])

    def _visible(self, cam: FloatArray, faces: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Line of sight from each camera to its face: centroid, else any of 3 inset points."""
        vis = ~_occluded_short(self.cave, cam, self.centroids[faces])
        blocked = np.flatnonzero(~vis)
        if blocked.size:
            tri = self.triangles[faces[blocked]]
            c = self.centroids[faces[blocked]][:, None, :]
            inset = (c + _INSET * (tri - c)).reshape(-1, 3)
            free = ~_occluded_short(self.cave, np.repeat(cam[blocked], 3, axis=0), inset)
            vis[blocked] = free.reshape(-1, 3).any(axis=1)
        return vis

    # --- metrics -------------------------------------------------------------------------------
    def _wall_geometry(self) -> tuple[FloatArray, FloatArray, NDArray[np.int64], FloatArray]:
        """Per face: station (m), angle around the section (deg), passage, height above floor.

        The angle is measured around the passage axis at mid-height: 0 floor, 90 left wall,
        180 ceiling, 270 right wall (left as seen looking along increasing station).
        """
        if self._wall is None:
            station, offset, passage = self.cave.locate(self.centroids)
            z_floor = np.empty(self.n_faces)
            half_h = np.empty(self.n_faces)
            for k, p in enumerate(self.cave.passages):  # a handful of passages, not faces
                sel = passage == k
                z_floor[sel] = np.interp(station[sel], p.station_m, p.floor[:, 2])
                half_h[sel] = 0.5 * np.interp(station[sel], p.station_m, p.height_m)
            z_rel = self.centroids[:, 2] - z_floor
            angle = np.degrees(np.arctan2(offset, half_h - z_rel)) % 360.0
            self._wall = (station, angle, passage.astype(np.int64), z_rel)
        return self._wall

    def wall_mask(self, margin_m: float = 0.25) -> NDArray[np.bool_]:
        """Faces of the passages themselves: not above their ceiling (the entrance shaft)."""
        station, _, passage, z_rel = self._wall_geometry()
        height = np.empty(self.n_faces)
        for k, p in enumerate(self.cave.passages):
            sel = passage == k
            height[sel] = np.interp(station[sel], p.station_m, p.height_m)
        return z_rel <= height + margin_m

    def fraction_mapped(
        self, res_mm2_per_px: ArrayLike, mask: NDArray[np.bool_] | None = None
    ) -> FloatArray | float:
        """Fraction of wall area (area-weighted faces in `mask`, default `wall_mask()`) mapped
        at or better than each resolution (mm^2/px), dimensionless."""
        m = self.wall_mask() if mask is None else mask
        res = np.atleast_1d(np.asarray(res_mm2_per_px, dtype=np.float64))
        a = self.area_m2[m]
        b = self.best_res_mm2_per_px[m]
        total = a.sum()
        # Sorted cumulative areas answer any number of thresholds in one pass.
        order = np.argsort(b)
        cum = np.concatenate([[0.0], np.cumsum(a[order])])
        k = np.searchsorted(b[order], res, side="right")
        frac = cum[k] / total if total > 0 else np.zeros(res.shape)
        return frac if np.ndim(res_mm2_per_px) else float(frac[0])

    def unmapped_area_m2(
        self, res_mm2_per_px: float | None = None, mask: NDArray[np.bool_] | None = None
    ) -> float:
        """Wall area (m^2) not yet mapped at or better than `res_mm2_per_px` (default: at all)."""
        m = self.wall_mask() if mask is None else mask
        r = self.max_res_mm2_per_px if res_mm2_per_px is None else float(res_mm2_per_px)
        return float(self.area_m2[m & ~(self.best_res_mm2_per_px <= r)].sum())

    def profile(
        self, res_mm2_per_px: float, bin_m: float = 1.0, passage: int = 0
    ) -> tuple[FloatArray, FloatArray]:
        """Coverage profile along a passage: (bin start stations (B,) m, fraction mapped (B,)).

        Fraction of the wall area in each `bin_m` of station mapped at or better than the
        resolution; NaN for bins with no wall.
        """
        if not bin_m > 0.0:
            raise ConfigError("profile.bin_m", bin_m, "must be > 0")
        station, _, pid, _ = self._wall_geometry()
        sel = self.wall_mask() & (pid == passage)
        p = self.cave.passages[passage]
        s0, s1 = float(p.station_m[0]), float(p.station_m[-1])
        edges = np.arange(s0, s1 + bin_m, bin_m)
        idx = np.clip(((station[sel] - s0) // bin_m).astype(np.int64), 0, edges.size - 1)
        area = np.bincount(idx, self.area_m2[sel], minlength=edges.size)
        good = self.best_res_mm2_per_px[sel] <= res_mm2_per_px
        mapped = np.bincount(idx, self.area_m2[sel] * good, minlength=edges.size)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(area > 0, mapped / area, np.nan)
        return edges, frac

    def unrolled(
        self, bin_m: float = 0.5, bin_deg: float = 7.5, passage: int = 0
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The wall unrolled: (station edges (S+1,), angle edges (A+1,), best res (A, S)).

        Each cell holds the worst best-resolution of the faces whose centroid falls in it (a
        cell counts as mapped at r only when all of it is); inf where unmapped, NaN where no
        face lies.
        """
        station, angle, pid, _ = self._wall_geometry()
        sel = self.wall_mask() & (pid == passage)
        p = self.cave.passages[passage]
        s_edges = np.arange(float(p.station_m[0]), float(p.station_m[-1]) + bin_m, bin_m)
        a_edges = np.arange(0.0, 360.0 + bin_deg, bin_deg)
        si = np.clip(np.searchsorted(s_edges, station[sel], side="right") - 1, 0, s_edges.size - 2)
        ai = np.clip((angle[sel] // bin_deg).astype(np.int64), 0, a_edges.size - 2)
        grid = np.full((a_edges.size - 1, s_edges.size - 1), -np.inf)
        np.maximum.at(grid, (ai, si), self.best_res_mm2_per_px[sel])
        grid[grid == -np.inf] = np.nan
        return s_edges, a_edges, grid

    def fresh(self) -> CoverageMap:
        """A map of the same cave with nothing seen, as the constructor with the same arguments
        builds it, without rebuilding the geometry: the faces, their KD-tree and the lazily
        built wall and panorama tables are shared (nothing writes them); what captures write
        (`best_res_mm2_per_px`, `t_s`, `robot`, the fields `reset` clears) is the new map's own."""
        new = object.__new__(type(self))
        new.__dict__.update(vars(self))
        new.best_res_mm2_per_px = self.best_res_mm2_per_px.copy()
        new.t_s = self.t_s.copy()
        new.robot = self.robot.copy()
        new.reset()
        return new


def face_edge_limit_m(camera: CameraModel, max_res_mm2_per_px: float) -> float:
    """Longest face edge a coverage map at `max_res_mm2_per_px` accepts, m: `MAX_EDGE_OF_RANGE`
    times the camera range there (inverse of eq. 6)."""
    return MAX_EDGE_OF_RANGE * float(camera.range_m(max_res_mm2_per_px))


def _check_face_size(triangles: FloatArray, limit_m: float, max_res: float) -> None:
    """Refuse a mesh with any face edge longer than `limit_m` (a loaded .glb, or a boolean
    library that merged coplanar faces into slabs): the map it would give means nothing."""
    edges = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
    coarse = edges > limit_m
    if not coarse.any():
        return
    advice_m = math.floor(limit_m * 100.0) / 100.0  # rounded down, so that following it works
    raise ConfigError(
        "cave.mesh",
        f"{int(coarse.sum())} of {len(edges)} faces with edges over {limit_m:.2f} m "
        f"(longest {float(edges.max()):.2f} m)",
        f"a coverage map at {max_res:g} mm^2/px needs every face edge at most "
        f"{limit_m:.2f} m ({MAX_EDGE_OF_RANGE:g} x the camera range there); generate the cave "
        "with a smaller cave.station_step_m or more cave.ring_vertices, or subdivide the mesh "
        f"(trimesh.remesh.subdivide_to_size(vertices, faces, max_edge={advice_m:.2f}))",
    )


def _firsts(sorted_keys: NDArray[np.int64]) -> NDArray[np.int64]:
    """Index of the first element of each run of equal keys in a sorted array."""
    if sorted_keys.size == 0:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])


def _occluded_short(cave: Cave, a: FloatArray, b: FloatArray) -> NDArray[np.bool_]:
    """`cave.occluded` on segments a -> b stopped _SHORTEN_M short of b."""
    d = b - a
    length = np.linalg.norm(d, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        b_short = b - d * np.minimum(_SHORTEN_M / length, 0.5)
    return cave.occluded(a, np.where(length > 0, b_short, b))
