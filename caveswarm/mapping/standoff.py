"""How close a resting robot's cameras can get to the wall: the finest resolution a cave allows.

A robot rests on the floor, its cameras at its centre (`SphereXRig`'s assumption), `radius_m`
above the floor, at most at the edge of the usable floor (the flat floor's half width less the
radius and `margin_m`, as the world's resting lattice places it). A level turret camera sees a
point when its elevation is inside the vertical half field of view; the floor ahead comes into
view at distance radius / sin(half FOV). The nearest point any camera sees, over the resting
places across the section, bounds the resolution from below (eq. 6): a goal finer than that
resolution maps no wall at all, so a scenario asking for it is refused before anything runs.

Geometry only, on the straight section (meanders and roughness bring some walls nearer, so the
bound is optimistic, never too strict): it is a necessary condition, not a guarantee of a map.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from caveswarm.cave.section import section_profile
from caveswarm.mapping.camera import CameraModel

_OFFSETS_FRAC = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])  # the resting lattice's lateral places


def nearest_view_m(
    width_m: float,
    height_m: float,
    floor_fraction: float,
    roof_exponent: float,
    radius_m: float,
    camera: CameraModel,
    margin_m: float = 0.15,
) -> float:
    """Distance (m) from a resting camera to the nearest wall point a level camera sees."""
    return _nearest(float(width_m), float(height_m), float(floor_fraction), float(roof_exponent),
                    float(radius_m), float(camera.fov_v_deg), float(margin_m))  # fmt: skip


@functools.lru_cache(maxsize=256)  # a sweep validates thousands of runs of a few caves
def _nearest(width_m, height_m, floor_fraction, roof_exponent, radius_m, fov_v_deg, margin_m):
    y, z = section_profile(width_m, height_m, floor_fraction, roof_exponent, 2048)
    half = max(0.5 * floor_fraction * width_m - radius_m - margin_m, 0.0)
    cam_y = _OFFSETS_FRAC * half
    tan_v = math.tan(math.radians(0.5 * fov_v_deg))
    dy = np.abs(y[None, :] - cam_y[:, None])
    dz = z[None, :] - radius_m
    seen = np.abs(dz) <= dy * tan_v
    d = np.hypot(dy, dz)
    in_plane = float(d[seen].min()) if seen.any() else math.inf
    floor_ahead = radius_m / math.sin(math.radians(0.5 * fov_v_deg))
    return min(in_plane, floor_ahead)
