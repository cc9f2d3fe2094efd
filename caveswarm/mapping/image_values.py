"""What an image is worth: the resolution (mm^2/px) at which a face is seen in an image, by
the coverage criterion (`range` or `footprint`), with motion blur; and the frame geometry it
rests on (frustum planes, frame crossings, the robot frame). `CoverageMap` (mapping/coverage.py)
calls these for the pairs of robots and faces it keeps, in the steps its module doc lists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from caveswarm.mapping.camera import CameraModel, ViewSet, rotation_world_to_camera

FloatArray = NDArray[np.float64]

# Where the frame and range samples sit, as a fraction of the way from centroid to vertex.
FRAME_INSET = 0.95
# Numerical slack (normalised image coordinates) on the frame edges.
FRAME_TOL = 1e-9


@dataclass(frozen=True)
class ViewFrames:
    """The images of a `ViewSet` in the robot frame (yaw removed), shared by all robots.

    r_t (K, 3, 3): transposed world-to-camera rotations (row vectors times r_t[k] are in camera
    k's frame); planes (4, 3, K): inward normals of each frustum's four side planes.
    """

    r_t: FloatArray
    planes: FloatArray

    @staticmethod
    def of(vs: ViewSet, cam: CameraModel) -> ViewFrames:
        """The frames of the images of `vs` taken with camera `cam`."""
        r_views = rotation_world_to_camera(vs.heading_rad, vs.elevation_rad)  # (K, 3, 3)
        planes = np.einsum("kji,qj->qik", r_views, side_planes_cam(cam))  # R^T n
        return ViewFrames(np.ascontiguousarray(r_views.transpose(0, 2, 1)), planes)


@dataclass(frozen=True)
class ImageValues:
    """The value (mm^2/px, smaller is better) of points and faces in images taken with
    `camera` by the coverage `criterion`, inf where coarser than `max_res_mm2_per_px`; frames
    are blurred over `exposure_s` by the camera's motion."""

    camera: CameraModel
    criterion: str
    max_res_mm2_per_px: float
    exposure_s: float

    def floor(self, rho: FloatArray, facing: FloatArray, radius_m: FloatArray) -> FloatArray:
        """A lower bound (mm^2/px) on the value of a face in any image of the pair's robot.

        rho: camera-to-centroid range, facing: distance from the camera to the face's plane
        (dot(normal, centroid - camera)), radius_m: the face's circumradius, m. Every point valued
        (the samples and, footprint, the frame crossings of the sample triangle) is within
        FRAME_INSET circumradii of the centroid and on the plane, so its range is at least s =
        max(rho - FRAME_INSET r, facing). Range: eq. 6 at s. Footprint: on the plane A = R(rho)
        cos^3(phi) / cos(alpha) = R(z) z / facing with z the depth, and in the frame z >= rho
        cos(phi_corner), so A >= R(s cos(phi_corner)) s cos(phi_corner) / facing. Blur only enlarges
        the value. Slack well above rounding (1e-9 m, 1e-6 relative on the plane distance, the frame
        tolerance in the corner angle) keeps it a bound; the footprint bound is not used within 1 cm
        of a face, where the frame tolerances are no longer small against the range.
        """
        cam = self.camera
        s = (
            np.maximum(
                (rho - FRAME_INSET * radius_m) * (1.0 - 1e-9),
                facing * (1.0 - 1e-6),
            )
            - 1e-9
        )
        s = np.maximum(s, 0.0)
        if self.criterion == "range":
            floor = cam.res_mm2_per_px(s)
        else:
            tol = 1e-5  # on tan(half field of view): the frame tests allow ~1e-9
            cos_corner = 1.0 / math.sqrt(
                1.0 + (cam.tan_half_h + tol) ** 2 + (cam.tan_half_v + tol) ** 2
            )
            z = s * cos_corner
            with np.errstate(divide="ignore", invalid="ignore"):
                floor = cam.res_mm2_per_px(z) * z / (facing * (1.0 + 1e-6) + 1e-9)
            floor = np.where(s >= 1e-2, floor, 0.0)
        return floor * (1.0 - 1e-9)

    def in_images(
        self,
        rel: FloatArray,
        rho: FloatArray,
        nrm: FloatArray,
        v: FloatArray,
        cand: NDArray[np.bool_],
        frames: ViewFrames,
        vs: ViewSet,
    ) -> FloatArray:
        """Resolution (mm^2/px) of each pair's face in each image (P, K): best over its samples.

        rel (P, Q, 3) samples and rho (P, Q) their ranges, nrm (P, 3) face normals and v (P, 3)
        camera velocities, all in the robot frame; cand (P, K) the images that may contain the
        face (inf elsewhere). The face's value in an image is the best of its samples inside the
        frame; for the footprint criterion, for a face the frame cuts, also the points where the
        sample triangle's edges cross the frame (off-axis pixels resolve smaller areas, so the
        sharpest part of such a face in the image is at the frame edge).
        """
        cam = self.camera
        omega = vs.angular_rate_rad_s
        cp, ck = np.nonzero(cand)  # the C (pair, image) combinations to look at
        q_rel = rel[cp]  # (C, Q, 3)
        # In each image's camera frame: one 3x3 product per combination.
        q_cam = q_rel @ frames.r_t[ck]
        x, y, z = q_cam[..., 0], q_cam[..., 1], q_cam[..., 2]
        inside = (np.abs(x) <= z * (cam.tan_half_h + FRAME_TOL)) & (
            np.abs(y) <= z * (cam.tan_half_v + FRAME_TOL)
        )  # (C, Q)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos_inc, v_perp = self.terms(rel, rho, nrm, v, omega)
        best = self.at(
            rho[cp],
            None if cos_inc is None else cos_inc[cp],
            z,
            inside,
            None if v_perp is None else (v_perp[cp], omega[ck][:, None]),
        ).min(axis=1)
        if self.criterion == "footprint":
            # Faces the frame cuts: their sharpest part in the image is at the frame edge.
            n_in = inside[:, :4].sum(axis=1)  # of the centroid and the vertex samples
            cut = np.flatnonzero((n_in > 0) & (n_in < 4))
            if cut.size:
                e_rel, e_cam, e_in = frame_crossings(
                    q_rel[cut, 1:4], q_cam[cut, 1:4], side_planes_cam(cam)
                )
                pc, kc = cp[cut], ck[cut]
                e_val = self.points(e_rel, e_cam, e_in, nrm[pc], v[pc], omega[kc])
                best[cut] = np.minimum(best[cut], e_val.min(axis=1))
        val = np.full(cand.shape, np.inf)
        val[cp, ck] = best
        return val

    def terms(
        self, p_rel: FloatArray, rho: FloatArray, nrm: FloatArray, v: FloatArray, omega: FloatArray
    ) -> tuple[FloatArray | None, FloatArray | None]:
        """View-independent terms at points p_rel (S, M, 3) at ranges rho (S, M), robot frame.

        cos_inc (S, M): cosine of the incidence on the face of normal nrm (S, 3), footprint
        criterion only; v_perp (S, M): camera speed across the ray (m/s) for velocity v (S, 3),
        only when something blurs (exposure, and v or a rotation rate in omega not zero).
        """
        cos_inc = None
        if self.criterion == "footprint":
            cos_inc = np.einsum("si,smi->sm", nrm, p_rel) / rho
        if not (self.exposure_s > 0.0 and (np.any(omega) or np.any(v))):
            return cos_inc, None
        along = np.einsum("smi,si->sm", p_rel, v) / rho
        v_perp = np.sqrt(np.maximum(np.einsum("si,si->s", v, v)[:, None] - along**2, 0))
        return cos_inc, v_perp

    def at(
        self,
        rho: FloatArray,
        cos_inc: FloatArray | None,
        depth: FloatArray,
        inside: NDArray[np.bool_],
        motion: tuple[FloatArray, FloatArray] | None,
    ) -> FloatArray:
        """Resolution (mm^2/px) at points (arrays broadcast); inf off the frame or above max_res.

        Criterion `range`: eq. 6 at the range rho (m); `footprint`:
        `CameraModel.footprint_mm2_per_px` with cos(off axis) = depth / rho (depth along the
        optical axis, m) and the incidence cosine cos_inc; both times the motion-blur factor
        (`CameraModel.blur_factor`) for motion = (speed across the ray m/s, rotation rate
        rad/s), None at rest.
        """
        cam = self.camera
        with np.errstate(divide="ignore", invalid="ignore"):
            val = cam.res_mm2_per_px(rho)
            if self.criterion == "footprint":
                # Off the frame the value is discarded; cos(off axis) is taken as 1 there
                # (points behind the camera would give a negative depth).
                cos_axis = np.where(inside, depth, rho) / rho
                val = np.where(cos_inc > 0.0, val * cos_axis**3 / cos_inc, np.inf)
            if motion is not None:
                val = val * cam.blur_factor(rho, motion[0], motion[1], self.exposure_s)
        return np.where(inside & (val <= self.max_res_mm2_per_px), val, np.inf)

    def points(
        self,
        p_rel: FloatArray,
        p_cam: FloatArray,
        inside: NDArray[np.bool_],
        nrm: FloatArray,
        v: FloatArray,
        omega: FloatArray,
    ) -> FloatArray:
        """Resolution (mm^2/px) at points (S, M, 3) given in the robot and the camera frame.

        inf where the point is outside the frame or coarser than max_res (`at`); v (S, 3)
        camera velocity, robot frame; omega (S,) rotation rate of each row's camera.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            rho = np.sqrt(np.einsum("smi,smi->sm", p_rel, p_rel))
            cos_inc, v_perp = self.terms(p_rel, rho, nrm, v, omega)
        motion = None if v_perp is None else (v_perp, omega[:, None])
        return self.at(rho, cos_inc, p_cam[..., 2], inside, motion)


def frustum_candidates(
    d_loc: FloatArray, radius_m: FloatArray, planes: FloatArray
) -> NDArray[np.bool_]:
    """(P, K) True where the face's bounding sphere may cut image k's frustum.

    Each image frustum is the intersection of four half-spaces through the camera centre;
    a sphere of radius r lies wholly outside when its centre is more than r outside one.
    """
    worst = d_loc @ planes[0]
    for j in range(1, 4):
        np.minimum(worst, d_loc @ planes[j], out=worst)
    return worst >= -radius_m[:, None]


def unyaw(v: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
    """Rotate vectors v (..., 3) by -yaw about z (world -> robot frame); c, s broadcast."""
    out = np.empty(np.broadcast_shapes(v.shape, np.shape(c) + (3,)))
    out[..., 0] = c * v[..., 0] + s * v[..., 1]
    out[..., 1] = -s * v[..., 0] + c * v[..., 1]
    out[..., 2] = v[..., 2]
    return out


def side_planes_cam(cam: CameraModel) -> FloatArray:
    """Inward unit normals (4, 3) of the frame's side planes, camera frame (x right, y down)."""
    ch, sh = cos_sin_atan(cam.tan_half_h)
    cv, sv = cos_sin_atan(cam.tan_half_v)
    return np.array([[-ch, 0.0, sh], [ch, 0.0, sh], [0.0, -cv, sv], [0.0, cv, sv]])


def frame_crossings(
    tri_rel: FloatArray, tri_cam: FloatArray, planes: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Points where the edges of triangles (S, 3, 3) cross the frame's side planes.

    Returns them in the robot and camera frames (S, 12, 3) (3 edges x 4 planes; a linear map
    keeps the crossing parameter) and whether each is a real crossing inside the frame.
    """
    a_c, b_c = tri_cam, np.roll(tri_cam, -1, axis=1)
    a_r, b_r = tri_rel, np.roll(tri_rel, -1, axis=1)
    da, db = a_c @ planes.T, b_c @ planes.T  # (S, 3 edges, 4 planes)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = da / (da - db)
    real = (da * db < 0.0) & (t >= 0.0) & (t <= 1.0)
    t = np.where(real, t, 0.0)[..., None]  # (S, 3, 4, 1)
    p_c = (a_c[:, :, None, :] + t * (b_c - a_c)[:, :, None, :]).reshape(-1, 12, 3)
    p_r = (a_r[:, :, None, :] + t * (b_r - a_r)[:, :, None, :]).reshape(-1, 12, 3)
    # On its own plane a crossing is at distance ~0: allow a little slack there.
    inside = np.all(p_c @ planes.T >= -1e-9 * (1.0 + np.abs(p_c[..., 2:3])), axis=2)
    return p_r, p_c, real.reshape(-1, 12) & inside


def cos_sin_atan(t: float) -> tuple[float, float]:
    """cos and sin of atan(t)."""
    h = math.hypot(1.0, t)
    return 1.0 / h, t / h
