"""Camera model: eq. 5 projection, eq. 6 and its inverse, tilted-wall footprint, the rig."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.mapping.camera import (
    TOP,
    TURRET,
    CameraModel,
    SphereXRig,
    camera_range_m,
    res_mm2_per_px,
    rotation_world_to_camera,
)

CAM = CameraModel()


def test_camera_ranges_of_table4() -> None:
    # Issue 5 acceptance: 1.959, 2.770, 3.917, 4.798, 6.194, 7.835 m (FACTS.md, Mapping).
    got = camera_range_m([5, 10, 20, 30, 50, 80])
    assert np.round(got, 3).tolist() == [1.959, 2.770, 3.917, 4.798, 6.194, 7.835]


def test_sensor_implied_by_field_of_view() -> None:
    # l_H l_V / f^2 = 4 tan(37.5 deg) tan(23.5 deg) = 1.33457 (FACTS.md).
    assert CAM.sensor_area_ratio == pytest.approx(1.33457, abs=1e-5)
    assert CAM.sensor_h_m == pytest.approx(3.8366e-3, rel=1e-4)
    assert CAM.sensor_v_m == pytest.approx(2.1740e-3, rel=1e-4)


def test_eq6_hand_value() -> None:
    # 1.334573 * (2000 mm)^2 / (1280 * 800) = 5.21318 mm^2 per pixel at 2 m.
    assert float(res_mm2_per_px(2.0)) == pytest.approx(5.21318, rel=1e-5)


@given(st.floats(0.01, 1e4))
def test_range_inverts_eq6(res: float) -> None:
    assert float(res_mm2_per_px(camera_range_m(res))) == pytest.approx(res, rel=1e-12)


def test_bad_resolution_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="res_mm2_per_px"):
        camera_range_m([5.0, -1.0])
    with pytest.raises(ConfigError, match="fov_h_deg"):
        CameraModel(fov_h_deg=180.0)


def test_projection_eq5_centre_and_corner() -> None:
    rot = rotation_world_to_camera(0.0, 0.0)  # looking along +x, level
    c = np.zeros(3)
    th, tv = CAM.tan_half_h, CAM.tan_half_v
    # On the axis: the principal point. At the top-left frame corner: pixel (0, 0). Left in the
    # image is +y in the world (heading +x), up is +z.
    pts = np.array([[3.0, 0.0, 0.0], [3.0, 3.0 * th, 3.0 * tv], [3.0, 0.0, -3.0 * tv * 0.5]])
    uv, depth, inside = CAM.project(pts, rot, c)
    np.testing.assert_allclose(uv[0], [640.0, 400.0], atol=1e-9)
    np.testing.assert_allclose(uv[1], [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(uv[2], [640.0, 600.0], atol=1e-9)
    np.testing.assert_allclose(depth, 3.0)
    assert inside.all()
    _, _, behind = CAM.project([[-3.0, 0.0, 0.0]], rot, c)
    assert not behind[0]


@given(st.floats(-10, 10), st.floats(-1.5, 1.5))
def test_rotations_are_proper(heading: float, elevation: float) -> None:
    r = rotation_world_to_camera(heading, elevation)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert abs(r[0, 2]) < 1e-12  # image x axis horizontal: no roll


def test_top_camera_looks_up() -> None:
    r = rotation_world_to_camera(0.3, math.pi / 2)
    np.testing.assert_allclose(r[2], [0.0, 0.0, 1.0], atol=1e-12)


def test_footprint_square_wall_equals_eq6_at_every_pixel() -> None:
    # A wall square to the axis at depth D: rho = D / cos(phi), alpha = phi, so the footprint
    # is eq. 6 at D for every pixel (pinhole magnification is uniform on a parallel plane).
    d = 2.5
    phi = np.radians([0.0, 10.0, 25.0, 40.0])
    got = CAM.footprint_mm2_per_px(d / np.cos(phi), np.cos(phi), np.cos(phi))
    np.testing.assert_allclose(got, res_mm2_per_px(d), rtol=1e-12)


def test_footprint_tilted_wall_hand_case() -> None:
    # On the axis (phi = 0) a wall tilted 60 deg: area / cos(60) = 2 x eq. 6 = 10.42636.
    got = CAM.footprint_mm2_per_px(2.0, 1.0, math.cos(math.radians(60.0)))
    assert float(got) == pytest.approx(10.42636, rel=1e-5)
    # Seen edge-on or from behind: never resolved.
    assert np.isinf(CAM.footprint_mm2_per_px(2.0, 1.0, 0.0))


def test_blur_factor_hand_case() -> None:
    f_px = math.sqrt(CAM.fx_px * CAM.fy_px)  # 875.95 px
    assert f_px == pytest.approx(875.95, abs=0.01)
    # 1 m/s across the ray at 2 m, 5 ms: b = 0.005 * 0.5 * 875.95 = 2.19 px -> factor 3.19.
    assert float(CAM.blur_factor(2.0, 1.0, 0.0, 0.005)) == pytest.approx(3.18988, rel=1e-4)
    # Turret at 1 rpm, 5 ms: 0.005 * 0.10472 * 875.95 = 0.4586 px.
    assert float(CAM.blur_factor(2.0, 0.0, 2 * math.pi / 60, 0.005)) == pytest.approx(
        1.4586, rel=1e-4
    )
    assert float(CAM.blur_factor(2.0, 0.0, 0.0, 0.005)) == 1.0


def test_panorama_covers_360_in_60_s() -> None:
    rig = SphereXRig()
    pano = rig.panorama()
    turret = pano.kind == TURRET
    assert turret.sum() == 12 and (pano.kind == TOP).sum() == 1
    assert pano.duration_s == pytest.approx(60.0)
    assert pano.t_offset_s.max() < 60.0
    # Every azimuth lies inside some turret image's horizontal field of view.
    az = np.radians(np.arange(0.0, 360.0, 0.25))
    delta = (az[:, None] - pano.heading_rad[turret][None, :] + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(delta).min(axis=1) <= math.radians(37.5))


def test_panorama_needs_enough_images() -> None:
    with pytest.raises(ConfigError, match="panorama_images"):
        SphereXRig(panorama_images=4)  # 4 x 75 deg < 360 deg
    assert len(SphereXRig(panorama_images=5).panorama()) == 6


def test_data_volume_and_stereo() -> None:
    rig = SphereXRig()
    assert rig.image_bytes() == pytest.approx(1280 * 800 * 3 / 10)
    assert rig.panorama_bytes() == pytest.approx(13 * 307200)
    # dZ = Z^2 d / (fx B) = 25 * 0.25 / (834.064 * 0.1) = 0.07493 m at 5 m.
    assert float(rig.stereo_depth_error_m(5.0)) == pytest.approx(0.074934, rel=1e-4)
    np.testing.assert_allclose(np.ptp(rig.stereo_camera_offsets_m()[:, 0]), 0.10)
