"""Where the SphereX rig can see from: geometry only (range and fields of view, no occlusion).

A robot resting on the floor takes a panorama with its yaw along the passage: the turret's
level cameras sweep a horizontal band of +-`v` (the vertical half field of view), the top
camera looks up with its wide (horizontal) axis across the passage. This decides which wall
faces a team can image at a resolution at all (the mission's target) and where a mapper should
stop; the coverage map then checks every image exactly, occlusion included.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from caveswarm.mapping.camera import SphereXRig


def rig_sees(rig: SphereXRig, range_m: float, cam: np.ndarray, tangent: np.ndarray,
             target: np.ndarray) -> np.ndarray:
    """True for pairs (row i: camera at cam[i] with passage tangent tangent[i], point target[i])
    where the point is within `range_m` and inside some image of a panorama."""
    v = target - cam
    dist = np.linalg.norm(v, axis=1)
    t = tangent / np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    along = np.einsum("ij,ij->i", v, t)
    across = t[:, 0] * v[:, 1] - t[:, 1] * v[:, 0]
    up = v[:, 2]
    horiz = np.hypot(along, across)
    c = rig.camera
    # Turret images are 360/K apart; a point is at most half that off some image's axis.
    half_gap = math.pi / rig.panorama_images
    tilt = math.radians(rig.turret_elevation_deg)
    elev = np.arctan2(up, horiz) - tilt
    turret = np.abs(np.tan(elev)) <= c.tan_half_v * math.cos(half_gap)
    top = rig.top_camera & (up > 0) & (np.abs(across) <= up * c.tan_half_h) & \
        (np.abs(along) <= up * c.tan_half_v)
    return (dist <= range_m) & (turret | top)


def faces_seen_from(rig: SphereXRig, range_m: float, cams: np.ndarray, tangents: np.ndarray,
                    centroids: np.ndarray, tree: cKDTree | None = None) -> np.ndarray:
    """Indices (into `centroids`) of the points some camera of `cams` could image."""
    tree = tree or cKDTree(centroids)
    seen = np.zeros(len(centroids), bool)
    # Small blocks in passage order: faces seen by earlier blocks are not tested again.
    for lo in range(0, len(cams), 32):
        block = slice(lo, lo + 32)
        pairs = cKDTree(cams[block]).sparse_distance_matrix(tree, range_m, output_type="ndarray")
        ci = pairs["i"].astype(np.int64) + lo
        fi = pairs["j"].astype(np.int64)
        keep = ~seen[fi]
        ci, fi = ci[keep], fi[keep]
        ok = rig_sees(rig, range_m, cams[ci], tangents[ci], centroids[fi])
        seen[fi[ok]] = True
    return np.flatnonzero(seen)


def resting_lattice(cave, radius_m: float, step_m: float, offsets_frac=(-1.0, 0.0, 1.0),
                    margin_m: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """Resting positions on a lattice over every passage floor (stations every `step_m`, lateral
    offsets at fractions of the usable floor half width) and the passage tangents there."""
    pts, tans = [], []
    for k, p in enumerate(cave.passages):
        s = np.arange(p.station_m[0], p.station_m[-1] + 1e-9, step_m)
        half = max(0.5 * cave.spec.floor_fraction * float(p.width_m[0]) - radius_m - margin_m,
                   0.0)
        ss, ff = np.meshgrid(s, np.asarray(offsets_frac) * half, indexing="ij")
        q = cave.floor_point(ss.ravel(), k, ff.ravel())
        i = np.clip(np.searchsorted(p.station_m, ss.ravel()), 0, len(p.station_m) - 1)
        ok = np.isfinite(q[:, 2])
        q[:, 2] += radius_m
        pts.append(q[ok])
        tans.append(p.tangent[i][ok])
    return np.concatenate(pts), np.concatenate(tans)
