"""The per-pixel ray-cast reference of `CoverageMap` (tests and validation only): one embree ray
through every pixel of every image, valued at the first face hit by the same criterion and blur.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from caveswarm.mapping.camera import CameraModel, SphereXRig, ViewSet, rotation_world_to_camera
from caveswarm.mapping.coverage import CoverageMap

if TYPE_CHECKING:
    from caveswarm.cave import Cave

FloatArray = NDArray[np.float64]


def reference_coverage(
    cave: Cave,
    positions: ArrayLike,
    yaw_rad: ArrayLike = 0.0,
    *,
    rig: SphereXRig | None = None,
    views: ViewSet | None = None,
    criterion: str = "range",
    max_res_mm2_per_px: float = 80.0,
    velocities_m_s: ArrayLike | None = None,
    stride_px: int = 1,
) -> FloatArray:
    """Per-pixel ray-cast reference: best resolution per face (F,), inf where never hit.

    Casts one embree ray through the centre of every pixel (every `stride_px`) of every image,
    takes the first face hit and its resolution at the hit point by the same criterion and blur
    as `CoverageMap`. Slow (one million rays per image): for tests and validation.
    """
    rig = rig or SphereXRig()
    cam: CameraModel = rig.camera
    vs = views if views is not None else rig.panorama()
    pos = np.atleast_2d(np.asarray(positions, dtype=np.float64))
    n = pos.shape[0]
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (n,))
    vel = (
        np.zeros((n, 3))
        if velocities_m_s is None
        else np.broadcast_to(np.asarray(velocities_m_s, dtype=np.float64), (n, 3))
    )
    probe = CoverageMap(cave, rig, criterion, max_res_mm2_per_px)
    normals = probe.normals
    rays_cam = cam.pixel_rays_cam(stride_px)  # (M, 3)
    best = np.full(len(normals), np.inf)
    for i in range(n):  # reference only: clarity over speed
        for k in range(len(vs)):
            rot = rotation_world_to_camera(yaw[i] + vs.heading_rad[k], vs.elevation_rad[k])
            dirs = rays_cam @ rot  # camera -> world: R^T d
            dist, face = cave.first_hit(
                np.broadcast_to(pos[i], dirs.shape), dirs, probe.query_radius_m
            )
            hit = face >= 0
            rho, f, d_c, d_w = dist[hit], face[hit], rays_cam[hit], dirs[hit]
            if criterion == "range":
                val = cam.res_mm2_per_px(rho)
            else:
                cos_inc = np.einsum("ij,ij->i", normals[f], d_w)
                val = cam.footprint_mm2_per_px(rho, d_c[:, 2], cos_inc)
            v = vel[i]
            along = d_w @ v
            v_perp = np.sqrt(np.maximum(v @ v - along**2, 0.0))
            val = val * cam.blur_factor(rho, v_perp, vs.angular_rate_rad_s[k], rig.exposure_s)
            keep = val <= max_res_mm2_per_px
            np.minimum.at(best, f[keep], val[keep])
    return best
