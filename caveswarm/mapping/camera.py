"""SphereX cameras: the pinhole model (paper eq. 5), area per pixel (eq. 6) and the camera rig.

Conventions
-----------
- World frame: metres, z up (the project's frame).
- Camera frame: OpenCV style, x to the right of the image, y down the image, z along the optical
  axis. Pixel (u, v) = (0, 0) is the top-left corner of the image; pixel centres sit at
  (i + 0.5, j + 0.5); the principal point is the image centre.
- A view direction is given by a heading (radians, counter-clockwise from world +x, seen from
  above) and an elevation (radians above the horizontal). The top camera has elevation pi/2.
- Resolution is the paper's "mm/pixel", which eq. 6 defines as an AREA per pixel: mm^2 per pixel
  (`res_mm2_per_px`). See shared/paper/FACTS.md, Mapping.

Numbers (paper, Mapping section and Table 1): 1280 x 800 px, 75 x 47 deg field of view,
f = 2.5 mm. The sensor size is not printed; it is implied by the field of view:
l_H = 2 f tan(37.5 deg) = 3.837 mm, l_V = 2 f tan(23.5 deg) = 2.174 mm, so the pixels are not
square (3.00 x 2.72 um). Eq. 6 only needs their area.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from caveswarm.errors import ConfigError

FloatArray = NDArray[np.float64]

M2_TO_MM2 = 1.0e6


@dataclass(frozen=True)
class CameraModel:
    """One pinhole camera (paper eq. 5 and eq. 6).

    Attributes are the paper's: pixel counts N_H x N_V, field of view (degrees), focal length f
    (metres). The sensor size l_H x l_V follows from the field of view.
    """

    n_h_px: int = 1280
    n_v_px: int = 800
    fov_h_deg: float = 75.0
    fov_v_deg: float = 47.0
    focal_length_m: float = 2.5e-3

    def __post_init__(self) -> None:
        for name in ("n_h_px", "n_v_px"):
            if getattr(self, name) < 1:
                raise ConfigError(f"camera.{name}", getattr(self, name), "must be >= 1")
        for name in ("fov_h_deg", "fov_v_deg"):
            value = getattr(self, name)
            if not 0.0 < value < 180.0:
                raise ConfigError(f"camera.{name}", value, "must be in (0, 180) degrees")
        if not self.focal_length_m > 0.0:
            raise ConfigError("camera.focal_length_m", self.focal_length_m, "must be > 0")

    # --- geometry derived from the field of view -------------------------------------------
    @property
    def tan_half_h(self) -> float:
        """tan of half the horizontal field of view (dimensionless)."""
        return math.tan(math.radians(self.fov_h_deg) / 2.0)

    @property
    def tan_half_v(self) -> float:
        """tan of half the vertical field of view (dimensionless)."""
        return math.tan(math.radians(self.fov_v_deg) / 2.0)

    @property
    def sensor_h_m(self) -> float:
        """Sensor width l_H = 2 f tan(FOV_H / 2), metres (implied by the field of view)."""
        return 2.0 * self.focal_length_m * self.tan_half_h

    @property
    def sensor_v_m(self) -> float:
        """Sensor height l_V = 2 f tan(FOV_V / 2), metres."""
        return 2.0 * self.focal_length_m * self.tan_half_v

    @property
    def sensor_area_ratio(self) -> float:
        """l_H l_V / f^2 = 4 tan(FOV_H/2) tan(FOV_V/2), dimensionless (1.33457 for SphereX).

        It is the solid-angle-like constant of eq. 6: the area seen by the whole image at depth D
        is this ratio times D^2.
        """
        return 4.0 * self.tan_half_h * self.tan_half_v

    @property
    def fx_px(self) -> float:
        """Focal length in horizontal pixels, f N_H / l_H (eq. 5 intrinsics)."""
        return self.n_h_px / (2.0 * self.tan_half_h)

    @property
    def fy_px(self) -> float:
        """Focal length in vertical pixels, f N_V / l_V (eq. 5 intrinsics)."""
        return self.n_v_px / (2.0 * self.tan_half_v)

    @property
    def n_px(self) -> int:
        """Pixels per image, N_H N_V."""
        return self.n_h_px * self.n_v_px

    @property
    def intrinsics(self) -> FloatArray:
        """The 3x3 matrix A of eq. 5 (pixels): [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]."""
        return np.array(
            [
                [self.fx_px, 0.0, self.n_h_px / 2.0],
                [0.0, self.fy_px, self.n_v_px / 2.0],
                [0.0, 0.0, 1.0],
            ]
        )

    # --- eq. 6 and its inverse --------------------------------------------------------------
    def res_mm2_per_px(self, depth_m: ArrayLike) -> FloatArray:
        """Wall area seen by one pixel at depth D (paper eq. 6), mm^2 per pixel.

        R(D) = l_H l_V D^2 / (N_H N_V f^2), exact for a wall square to the optical axis at
        depth D (m). The paper calls it "resolution in mm/pixel"; it is an area.
        """
        depth = np.asarray(depth_m, dtype=np.float64)
        return self.sensor_area_ratio * depth**2 / self.n_px * M2_TO_MM2

    def range_m(self, res_mm2_per_px: ArrayLike) -> FloatArray:
        """Camera range for a resolution: the inverse of eq. 6, metres.

        D = sqrt(r N_H N_V f^2 / (l_H l_V)); 1.959, 2.770, 3.917, 4.798, 6.194, 7.835 m for
        r = 5, 10, 20, 30, 50, 80 mm^2/px (Table 4 prints them to 2 decimals).
        """
        res = np.asarray(res_mm2_per_px, dtype=np.float64)
        if np.any(~(res > 0.0)):
            raise ConfigError("res_mm2_per_px", res_mm2_per_px, "must be > 0 mm^2 per pixel")
        return np.sqrt(res / M2_TO_MM2 * self.n_px / self.sensor_area_ratio)

    def footprint_mm2_per_px(
        self, range_m: ArrayLike, cos_off_axis: ArrayLike, cos_incidence: ArrayLike
    ) -> FloatArray:
        """True area of one pixel's footprint on a tilted wall, mm^2 per pixel.

        A pixel at angle phi off the optical axis subtends the solid angle
        (l_H l_V / (N_H N_V f^2)) cos^3(phi); at range rho (m, along the ray) on a surface whose
        normal makes the angle alpha with the ray it covers

            A = (l_H l_V / (N_H N_V f^2)) rho^2 cos^3(phi) / cos(alpha).

        For a wall square to the axis at depth D (rho = D / cos phi, alpha = phi) this is eq. 6
        exactly, at every pixel. Derived here (pinhole geometry); not in the paper.
        """
        rho = np.asarray(range_m, dtype=np.float64)
        cphi = np.asarray(cos_off_axis, dtype=np.float64)
        calpha = np.asarray(cos_incidence, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            area = self.res_mm2_per_px(rho) * cphi**3 / calpha
        return np.where(calpha > 0.0, area, np.inf)

    def blur_factor(
        self,
        range_m: ArrayLike,
        speed_perp_m_s: ArrayLike,
        angular_rate_rad_s: ArrayLike,
        exposure_s: float,
    ) -> FloatArray:
        """Factor (>= 1) by which motion blur enlarges the area a pixel resolves, dimensionless.

        During an exposure t_e the image of a point moves by
        b = t_e (v_perp / rho + omega) f_px pixels, with v_perp the camera speed across the ray
        (m/s), rho the range (m) and omega the rotation rate of the camera (rad/s). The footprint
        is smeared along one axis from 1 to 1 + b pixels, so the area it resolves grows by
        (1 + b). f_px is the geometric mean of fx and fy (the blur direction varies).
        Our model (not in the paper, which only says images are also taken in flight).
        """
        rho = np.asarray(range_m, dtype=np.float64)
        f_px = math.sqrt(self.fx_px * self.fy_px)
        with np.errstate(divide="ignore", invalid="ignore"):
            blur_px = exposure_s * (np.asarray(speed_perp_m_s) / rho + angular_rate_rad_s) * f_px
        return 1.0 + np.nan_to_num(np.abs(blur_px), nan=0.0, posinf=np.inf)

    # --- eq. 5 -------------------------------------------------------------------------------
    def project(
        self, points_w: ArrayLike, rot_wc: ArrayLike, cam_pos_w: ArrayLike
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Project world points to pixels with eq. 5, s m' = A [R T] M'.

        points_w (..., 3) m; rot_wc (..., 3, 3) world-to-camera rotation R; cam_pos_w (..., 3)
        the camera centre C (so T = -R C). Returns (uv (..., 2) pixels, depth s (...,) m along
        the optical axis, in_image (...,) bool: in front of the camera and inside the frame).
        """
        pc = np.einsum(
            "...ij,...j->...i", np.asarray(rot_wc), np.asarray(points_w) - np.asarray(cam_pos_w)
        )
        homog = np.einsum("ij,...j->...i", self.intrinsics, pc)
        depth = homog[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = homog[..., :2] / depth[..., None]
        in_image = (
            (depth > 0.0)
            & (uv[..., 0] >= 0.0)
            & (uv[..., 0] <= self.n_h_px)
            & (uv[..., 1] >= 0.0)
            & (uv[..., 1] <= self.n_v_px)
        )
        return uv, depth, in_image

    def pixel_rays_cam(self, stride: int = 1) -> FloatArray:
        """Unit ray directions (M, 3) through pixel centres, camera frame (every `stride` px)."""
        u = np.arange(0, self.n_h_px, stride) + 0.5
        v = np.arange(0, self.n_v_px, stride) + 0.5
        uu, vv = np.meshgrid(u, v)
        d = np.stack(
            [
                (uu.ravel() - self.n_h_px / 2.0) / self.fx_px,
                (vv.ravel() - self.n_v_px / 2.0) / self.fy_px,
                np.ones(uu.size),
            ],
            axis=1,
        )
        return d / np.linalg.norm(d, axis=1, keepdims=True)


DEFAULT_CAMERA = CameraModel()


def res_mm2_per_px(depth_m: ArrayLike, camera: CameraModel = DEFAULT_CAMERA) -> FloatArray:
    """Eq. 6 for the SphereX camera: mm^2 per pixel at depth `depth_m` (m)."""
    return camera.res_mm2_per_px(depth_m)


def camera_range_m(res: ArrayLike, camera: CameraModel = DEFAULT_CAMERA) -> FloatArray:
    """Inverse of eq. 6 for the SphereX camera: range (m) for `res` mm^2 per pixel."""
    return camera.range_m(res)


def rotation_world_to_camera(heading_rad: ArrayLike, elevation_rad: ArrayLike) -> FloatArray:
    """World-to-camera rotations R (..., 3, 3) for view headings and elevations (radians).

    Rows are the camera axes in world coordinates: right (x), down (y), forward (z); right is
    horizontal, so the image is never rolled. Elevation pi/2 looks straight up (top camera).
    """
    psi = np.asarray(heading_rad, dtype=np.float64)
    theta = np.asarray(elevation_rad, dtype=np.float64)
    psi, theta = np.broadcast_arrays(psi, theta)
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
    fwd = np.stack([ct * cp, ct * sp, st], axis=-1)
    right = np.stack([sp, -cp, np.zeros_like(cp)], axis=-1)
    down = np.cross(fwd, right)
    return np.stack([right, down, fwd], axis=-2)


TOP, TURRET = 0, 1
"""Camera kinds in a `ViewSet`."""


@dataclass(frozen=True)
class ViewSet:
    """The images one robot takes at one station, relative to the robot's yaw.

    All arrays have length K (images). heading_rad is relative to the robot yaw; t_offset_s is
    the time of each image after the start of the set; angular_rate_rad_s is the rotation rate of
    the camera during the exposure (blur); kind is TOP or TURRET.
    """

    heading_rad: FloatArray
    elevation_rad: FloatArray
    t_offset_s: FloatArray
    angular_rate_rad_s: FloatArray
    kind: NDArray[np.int64]
    duration_s: float

    def __len__(self) -> int:
        return int(self.heading_rad.shape[0])


@dataclass(frozen=True)
class SphereXRig:
    """The SphereX camera rig: one top camera and a stereo pair on a turret (paper, Mapping).

    The turret turns 360 deg at `turret_rpm` (1 rpm: a panorama takes 60 s). A panorama is
    `panorama_images` turret headings spaced evenly over 360 deg, each exposed at the moment the
    turret points there, plus one top-camera image. With `stop_and_shoot` the turret pauses for
    each exposure (no rotation blur); otherwise it turns during the exposure.

    Assumptions (not in the paper): all optical centres at the robot centre for coverage (the
    offsets, <= 0.15 m, are below a mesh face); turret cameras level (`turret_elevation_deg`);
    stereo baseline 0.10 m inside the 0.30 m sphere; 5 ms exposure (robots carry lights);
    images of 24 bit/px compressed 10:1.
    """

    camera: CameraModel = field(default_factory=CameraModel)
    top_camera: bool = True
    turret_rpm: float = 1.0
    panorama_images: int = 12
    turret_elevation_deg: float = 0.0
    stop_and_shoot: bool = True
    stereo_baseline_m: float = 0.10
    exposure_s: float = 0.005
    bits_per_px: float = 24.0
    compression_ratio: float = 10.0

    def __post_init__(self) -> None:
        min_images = math.ceil(360.0 / self.camera.fov_h_deg)
        if self.panorama_images < min_images:
            raise ConfigError(
                "rig.panorama_images",
                self.panorama_images,
                f"must be >= {min_images} to cover 360 deg with a {self.camera.fov_h_deg} deg lens",
            )
        positive = ("turret_rpm", "stereo_baseline_m", "bits_per_px", "compression_ratio")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"rig.{name}", getattr(self, name), "must be > 0")
        if not self.exposure_s >= 0.0:
            raise ConfigError("rig.exposure_s", self.exposure_s, "must be >= 0 s")
        if not -90.0 < self.turret_elevation_deg < 90.0:
            raise ConfigError(
                "rig.turret_elevation_deg", self.turret_elevation_deg, "must be in (-90, 90)"
            )

    @property
    def turret_rate_rad_s(self) -> float:
        """Turret angular rate, rad/s (1 rpm = 2 pi / 60)."""
        return self.turret_rpm * 2.0 * math.pi / 60.0

    @property
    def panorama_duration_s(self) -> float:
        """Time of one full turret turn, s (60 s at 1 rpm): the paper's "1 min" per stop."""
        return 60.0 / self.turret_rpm

    def panorama_headings_rad(self) -> FloatArray:
        """Turret headings (rad, relative to the robot yaw) of one panorama, evenly spaced."""
        return np.arange(self.panorama_images) * (2.0 * math.pi / self.panorama_images)

    def panorama(self) -> ViewSet:
        """The images of one panorama: the turret headings in turning order, then the top image.

        Image k of the turret is exposed at k T / K (T the turn time); the top image at 0.
        """
        k = self.panorama_images
        rate = 0.0 if self.stop_and_shoot else self.turret_rate_rad_s
        heads = self.panorama_headings_rad()
        elev = np.full(k, math.radians(self.turret_elevation_deg))
        t_off = np.arange(k) * (self.panorama_duration_s / k)
        rates = np.full(k, rate)
        kinds = np.full(k, TURRET, dtype=np.int64)
        if self.top_camera:
            heads = np.append(heads, 0.0)
            elev = np.append(elev, math.pi / 2.0)
            t_off = np.append(t_off, 0.0)
            rates = np.append(rates, 0.0)
            kinds = np.append(kinds, TOP)
        return ViewSet(heads, elev, t_off, rates, kinds, self.panorama_duration_s)

    def snapshot(self, turret_heading_rad: float = 0.0, top: bool | None = None) -> ViewSet:
        """One instant: the turret camera at `turret_heading_rad` (relative) and the top camera.

        Used for images taken in flight; the turret turns during the exposure unless
        `stop_and_shoot`.
        """
        top = self.top_camera if top is None else top
        rate = 0.0 if self.stop_and_shoot else self.turret_rate_rad_s
        heads = [turret_heading_rad] + ([0.0] if top else [])
        elev = [math.radians(self.turret_elevation_deg)] + ([math.pi / 2.0] if top else [])
        kinds = [TURRET] + ([TOP] if top else [])
        rates = [rate] + ([0.0] if top else [])
        n = len(heads)
        return ViewSet(
            np.array(heads, dtype=np.float64),
            np.array(elev, dtype=np.float64),
            np.zeros(n),
            np.array(rates, dtype=np.float64),
            np.array(kinds, dtype=np.int64),
            0.0,
        )

    def image_bytes(self) -> float:
        """Data volume of one compressed image, bytes: N_H N_V bits_per_px / 8 / compression."""
        return self.camera.n_px * self.bits_per_px / 8.0 / self.compression_ratio

    def panorama_bytes(self) -> float:
        """Data volume of one panorama (turret images plus the top image), bytes."""
        return len(self.panorama()) * self.image_bytes()

    def stereo_depth_error_m(
        self, depth_m: ArrayLike, disparity_error_px: float = 0.25
    ) -> FloatArray:
        """Depth uncertainty of the turret stereo pair, metres: dZ = Z^2 d_err / (f_px B).

        Standard stereo triangulation (not in the paper) with baseline B = stereo_baseline_m and
        the horizontal focal length in pixels.
        """
        z = np.asarray(depth_m, dtype=np.float64)
        return z**2 * disparity_error_px / (self.camera.fx_px * self.stereo_baseline_m)

    def stereo_camera_offsets_m(self) -> FloatArray:
        """Offsets (2, 3) of the left and right turret cameras in the camera frame, metres."""
        b = self.stereo_baseline_m / 2.0
        return np.array([[-b, 0.0, 0.0], [b, 0.0, 0.0]])
