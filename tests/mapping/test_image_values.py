"""What an image is worth (`mapping.image_values`): values at points, the frustum test, frame
crossings, and the lower bound the coverage map drops pairs by."""

import numpy as np

from caveswarm.mapping.camera import SphereXRig
from caveswarm.mapping.image_values import (
    ImageValues,
    ViewFrames,
    frame_crossings,
    frustum_candidates,
    side_planes_cam,
)

RIG = SphereXRig()
CAM = RIG.camera


def _in_frame(p_cam):
    x, y, z = p_cam[..., 0], p_cam[..., 1], p_cam[..., 2]
    return (np.abs(x) <= z * CAM.tan_half_h) & (np.abs(y) <= z * CAM.tan_half_v)


def test_range_value_is_eq6_inside_the_frame_and_under_max_res():
    iv = ImageValues(CAM, "range", 20.0, 0.0)
    rho = np.linspace(0.5, 30.0, 200)
    inside = np.arange(200) % 3 > 0
    got = iv.at(rho, None, rho, inside, None)
    want = CAM.res_mm2_per_px(rho)
    np.testing.assert_array_equal(got, np.where(inside & (want <= 20.0), want, np.inf))


def test_frustum_candidates_keep_every_sphere_that_meets_a_frustum():
    vs = RIG.panorama()
    frames = ViewFrames.of(vs, CAM)
    rng = np.random.default_rng(0)
    centres = rng.normal(0.0, 5.0, (400, 3))
    radius = rng.uniform(0.0, 0.5, 400)
    cand = frustum_candidates(centres, radius, frames.planes)
    # Points of each sphere inside image k's frustum: then k must be a candidate.
    hits = 0
    for _ in range(30):
        d = rng.normal(size=(400, 3))
        d *= (radius * rng.random(400) / np.linalg.norm(d, axis=1))[:, None]
        p_cam = np.einsum("pi,kij->pkj", centres + d, frames.r_t)  # (400, K, 3)
        seen = _in_frame(p_cam)
        assert not (seen & ~cand).any()
        hits += seen.sum()
    assert hits > 1000 and not cand.all()


def test_frame_crossings_lie_on_the_frame_edges():
    rng = np.random.default_rng(1)
    tri = rng.normal(0.0, 1.0, (300, 3, 3)) + [0.0, 0.0, 3.0]
    planes = side_planes_cam(CAM)
    _, p_cam, ok = frame_crossings(tri, tri, planes)
    on_plane = np.min(np.abs(p_cam @ planes.T), axis=2)
    assert ok.any()
    np.testing.assert_allclose(on_plane[ok], 0.0, atol=1e-9)
    assert np.all(p_cam[ok] @ planes.T >= -1e-9 * (1 + np.abs(p_cam[ok][:, 2:3])))


def test_floor_is_a_lower_bound_on_the_value():
    iv = ImageValues(CAM, "footprint", 80.0, 0.0)
    rng = np.random.default_rng(2)
    rho = rng.uniform(0.5, 20.0, 500)
    facing = rho * rng.uniform(0.05, 1.0, 500)
    floor = iv.floor(rho, facing, np.zeros(500))
    # A point at range rho, depth rho cos(phi) inside the frame, incidence facing / rho.
    cos_axis = rng.uniform(1.0 / np.sqrt(1 + CAM.tan_half_h**2 + CAM.tan_half_v**2), 1.0, 500)
    val = iv.at(rho, facing / rho, rho * cos_axis, np.ones(500, bool), None)
    fin = np.isfinite(val)
    assert fin.any() and np.all(floor[fin] <= val[fin])
