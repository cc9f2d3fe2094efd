"""Coverage map: hand-computed walls, occlusion by a boulder, batching, monotonicity, metrics,
and (slow) recall and precision against a per-pixel ray cast."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from caveswarm.cave import Cave, generate, preset
from caveswarm.cave.rays import RayCaster
from caveswarm.mapping.camera import CameraModel, SphereXRig
from caveswarm.mapping.coverage import CoverageMap
from caveswarm.mapping.coverage_reference import reference_coverage

CAM = CameraModel()
LEVEL = SphereXRig().snapshot(0.0, top=False)  # one level turret image along the robot yaw


class RoomCave:
    """A stand-in for `Cave` with only what the coverage map uses: a mesh and occlusion."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.mesh = mesh
        self.rays = RayCaster(np.asarray(mesh.vertices), np.asarray(mesh.faces))

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.rays.occluded(a, b)


@functools.lru_cache(maxsize=4)
def room(
    tilt_deg: float = 0.0, boulder: tuple[float, float, float, float] | None = None
) -> RoomCave:
    """Free space: a box whose +x wall passes through (2, 0, 0), turned by `tilt_deg` about the
    vertical through that point; normals point out of the free space (trimesh's box: outward).
    Optionally a boulder sphere (x, y, z, r), its normals turned into the rock."""
    box = trimesh.creation.box(extents=(6.0, 16.0, 6.0))
    box.apply_translation((-1.0, 0.0, 0.0))  # x in [-4, 2]
    box = box.subdivide_to_size(0.25)
    # Finer faces where the tests look: the +x wall (0.1 m), and near its centre (~2 cm).
    for size, reach in ((0.1, 4.0), (0.05, 0.5), (0.025, 0.25), (0.0125, 0.12)):
        for _ in range(3):
            c = box.triangles_center
            near = (np.abs(c[:, 0] - 2.0) < 1e-9) & (np.abs(c[:, 1:]).max(axis=1) < reach)
            big = box.area_faces > 0.5 * size**2
            if not (near & big).any():
                break
            box = box.subdivide(np.flatnonzero(near & big))
    turn = trimesh.transformations.rotation_matrix(
        math.radians(tilt_deg), (0.0, 0.0, 1.0), (2.0, 0.0, 0.0)
    )
    box.apply_transform(turn)
    parts = [box]
    if boulder is not None:
        ball = trimesh.creation.icosphere(subdivisions=4, radius=boulder[3])
        ball.apply_translation(boulder[:3])
        ball.invert()  # free space is outside the ball: normals into the rock
        parts.append(ball)
    return RoomCave(trimesh.util.concatenate(parts))


def face_at(cov: CoverageMap, point: tuple[float, float, float]) -> int:
    return int(np.argmin(np.linalg.norm(cov.centroids - np.asarray(point), axis=1)))


@functools.lru_cache(maxsize=4)
def small_cave(seed: int = 3) -> Cave:
    return generate(
        preset("paper", length_m=60.0, boulders_per_100m=20.0, roughness_amp_m=0.15, sinuosity=1.2),
        seed,
    )


# --- hand-computed cases on a flat wall ------------------------------------------------------
def test_square_wall_range_and_footprint_equal_eq6() -> None:
    cave = room()
    for criterion in ("range", "footprint"):
        cov = CoverageMap(cave, criterion=criterion)  # type: ignore[arg-type]
        cov.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL)
        f = face_at(cov, (2.0, 0.0, 0.0))
        # eq. 6 at D = 2 m: 5.2132 mm^2/px; the face's nearest sample is within 3 cm of the axis.
        assert cov.best_res_mm2_per_px[f] == pytest.approx(5.2132, rel=2e-3)


def test_tilted_wall_footprint_is_eq6_over_cos_incidence() -> None:
    cave = room(tilt_deg=60.0)
    rng = CoverageMap(cave, criterion="range")  # type: ignore[arg-type]
    fpt = CoverageMap(cave, criterion="footprint")  # type: ignore[arg-type]
    for cov in (rng, fpt):
        cov.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL)
    f = face_at(rng, (2.0, 0.0, 0.0))
    # Faces of ~1 cm there: along a wall at 60 deg the range changes 0.87 cm per cm.
    assert rng.best_res_mm2_per_px[f] == pytest.approx(5.2132, rel=1.5e-2)
    # Incidence 60 deg on the axis: 5.2132 / cos(60 deg) = 10.4264 mm^2/px.
    assert fpt.best_res_mm2_per_px[f] == pytest.approx(10.4264, rel=1.5e-2)


def test_range_criterion_cuts_at_the_camera_range() -> None:
    # max 20 mm^2/px: range 3.917 m. Wall at 2 m: a disc of radius sqrt(3.917^2 - 4) = 3.368 m
    # on the wall around the axis, cut by the frame (half-width 2 tan 37.5 = 1.535 m).
    cov = CoverageMap(room(), max_res_mm2_per_px=20.0)  # type: ignore[arg-type]
    cov.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL)
    wall = np.abs(cov.centroids[:, 0] - 2.0) < 1e-6
    y, z = cov.centroids[:, 1], cov.centroids[:, 2]
    th, tv, m = 2.0 * CAM.tan_half_h, 2.0 * CAM.tan_half_v, 0.08  # m: faces are 0.1 m here
    in_frame = (np.abs(y) < th - m) & (np.abs(z) < tv - m)
    out_frame = (np.abs(y) > th + m) | (np.abs(z) > tv + m)
    seen = np.isfinite(cov.best_res_mm2_per_px)
    assert seen[wall & in_frame].all()
    assert not seen[wall & out_frame].any()
    # Nothing farther than the range (plus a face) is marked, on any wall.
    far = np.linalg.norm(cov.centroids, axis=1) > 3.917 + cov.circumradius_m
    assert not seen[far].any()
    values = cov.best_res_mm2_per_px[seen]
    assert values.max() <= 20.0


def test_boulder_hides_the_wall_behind_it() -> None:
    cave = room(boulder=(1.0, 0.0, 0.0, 0.3))
    cov = CoverageMap(cave)  # type: ignore[arg-type]
    cov.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL)
    wall = np.abs(cov.centroids[:, 0] - 2.0) < 1e-6
    r_wall = np.hypot(cov.centroids[:, 1], cov.centroids[:, 2])
    seen = np.isfinite(cov.best_res_mm2_per_px)
    # Shadow cone half-angle asin(0.3 / 1) = 17.46 deg: radius 0.63 m on the wall at x = 2.
    assert not seen[wall & (r_wall < 0.5)].any()
    # Around the shadow, inside the frame (half-height 2 tan 23.5 deg = 0.87 m at the wall):
    ring = wall & (r_wall > 0.8) & (r_wall < 1.2) & (np.abs(cov.centroids[:, 2]) < 0.75)
    assert ring.sum() > 100 and seen[ring].all()
    # The boulder's own near side is seen, its far side is not.
    ball = np.linalg.norm(cov.centroids - [1.0, 0.0, 0.0], axis=1) < 0.31
    near = ball & (cov.centroids[:, 0] < 0.85)
    back = ball & (cov.centroids[:, 0] > 1.1)
    assert seen[near].mean() > 0.95
    assert not seen[back].any()


def test_motion_blur_worsens_in_flight_images() -> None:
    cave = room()
    rest = CoverageMap(cave)  # type: ignore[arg-type]
    fly = CoverageMap(cave)  # type: ignore[arg-type]
    rest.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL)
    fly.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL, velocities_m_s=[[0.0, 1.0, 0.0]])
    f = face_at(rest, (2.0, 0.0, 0.0))
    # 1 m/s across the ray at 2 m, 5 ms exposure: factor 3.19 (see test_camera).
    ratio = fly.best_res_mm2_per_px[f] / rest.best_res_mm2_per_px[f]
    assert ratio == pytest.approx(float(CAM.blur_factor(2.0, 1.0, 0.0, 0.005)), rel=2e-3)
    # Flying along the ray blurs nothing at the image centre.
    along = CoverageMap(cave)  # type: ignore[arg-type]
    along.capture([[0.0, 0.0, 0.0]], 0.0, views=LEVEL, velocities_m_s=[[1.0, 0.0, 0.0]])
    assert along.best_res_mm2_per_px[f] == pytest.approx(rest.best_res_mm2_per_px[f], rel=1e-3)


# --- on generated caves ------------------------------------------------------------------------
def robots_on_floor(cave: Cave, stations: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    pos = cave.floor_point(stations, offset_m=offsets)
    pos[:, 2] += 0.15
    return pos


def test_many_robots_in_one_call_equal_one_by_one(paper_cave: Cave) -> None:
    st = np.linspace(10.0, 240.0, 36)
    pos = robots_on_floor(paper_cave, st, np.zeros(36))
    yaw = np.linspace(0.0, 3.0, 36)
    batch = CoverageMap(paper_cave)
    batch.capture(pos, yaw, t_s=100.0, robot_ids=np.arange(36) + 5)
    single = CoverageMap(paper_cave)
    for i in range(36):
        single.capture(pos[i : i + 1], yaw[i], t_s=100.0, robot_ids=i + 5)
    np.testing.assert_array_equal(batch.best_res_mm2_per_px, single.best_res_mm2_per_px)
    seen = np.isfinite(batch.best_res_mm2_per_px)
    assert seen.sum() > 10_000
    assert set(np.unique(batch.robot[seen])) <= set(range(5, 41))
    assert np.all((batch.t_s[seen] >= 100.0) & (batch.t_s[seen] < 160.0))


def test_coverage_only_improves(paper_cave: Cave) -> None:
    rng = np.random.default_rng(4)
    cov = CoverageMap(paper_cave)
    prev = cov.best_res_mm2_per_px.copy()
    for step in range(6):
        st = rng.uniform(5.0, 60.0, 4)
        pos = robots_on_floor(paper_cave, st, rng.uniform(-1.2, 1.2, 4))
        vel = rng.normal(0.0, 3.0, (4, 3)) * (step % 2)  # every other step in flight
        res = cov.capture(pos, rng.uniform(0, 6.3, 4), t_s=60.0 * step, velocities_m_s=vel)
        now = cov.best_res_mm2_per_px
        assert np.all(now <= prev)
        changed = np.flatnonzero(now < prev)
        np.testing.assert_array_equal(np.sort(res.improved), changed)
        assert np.all(cov.t_s[changed] >= 60.0 * step)
        prev = now.copy()
    # The same panorama again adds nothing.
    again = cov.capture(pos, 0.0, t_s=1e4, velocities_m_s=vel)
    st_again = cov.capture(pos, 0.0, t_s=2e4, velocities_m_s=vel)
    assert st_again.improved.size == 0 and again.n_images == 4 * 13


def test_metrics(paper_cave: Cave) -> None:
    cov = CoverageMap(paper_cave)
    assert cov.fraction_mapped(80.0) == 0.0
    total = cov.area_m2[cov.wall_mask()].sum()
    assert cov.unmapped_area_m2() == pytest.approx(total)
    pos = robots_on_floor(paper_cave, np.arange(20.0, 100.0, 4.0), np.zeros(20))
    res = cov.capture(pos, 0.0)
    frac = cov.fraction_mapped([5.0, 10.0, 20.0, 80.0])
    assert np.all(np.diff(frac) >= 0) and 0.3 < frac[-1] < 1.0
    mapped = cov.area_m2[cov.wall_mask() & (cov.best_res_mm2_per_px <= 20.0)].sum()
    assert cov.unmapped_area_m2(20.0) == pytest.approx(total - mapped)
    edges, prof = cov.profile(80.0, bin_m=1.0)
    mid = (edges >= 30.0) & (edges < 85.0)
    far = (edges >= 120.0) & (edges < 240.0)
    assert np.nanmin(prof[mid]) > 0.5 and np.nanmax(prof[far]) == 0.0
    s_edges, a_edges, grid = cov.unrolled()
    assert grid.shape == (a_edges.size - 1, s_edges.size - 1)
    assert res.data_bytes.tolist() == [13 * 307200.0] * 20


def test_unrolled_figure(paper_cave: Cave, tmp_path: Path) -> None:
    from caveswarm.viz.mapping_figures import plot_unrolled_coverage

    cov = CoverageMap(paper_cave)
    cov.capture(robots_on_floor(paper_cave, np.array([10.0, 16.0]), np.zeros(2)), 0.0)
    out = plot_unrolled_coverage(cov, tmp_path / "wall.png")
    assert out.read_bytes()[:4] == b"\x89PNG"


# --- against the per-pixel ray cast ------------------------------------------------------------
def _agreement(criterion: str, seed: int) -> tuple[float, float]:
    cave = small_cave(seed)
    pos = robots_on_floor(cave, np.array([15.0, 30.0, 45.0]), np.array([0.0, 1.0, -0.8]))
    yaw = np.array([0.3, 1.0, -2.0])
    cov = CoverageMap(cave, criterion=criterion)
    cov.capture(pos, yaw)
    ref = reference_coverage(cave, pos, yaw, criterion=criterion)
    ours, truth = np.isfinite(cov.best_res_mm2_per_px), np.isfinite(ref)
    both = (ours & truth).sum()
    return both / truth.sum(), both / ours.sum()


@pytest.mark.slow
def test_recall_precision_against_per_pixel_ray_cast_range() -> None:
    recall, precision = _agreement("range", 3)
    assert recall >= 0.99 and precision >= 0.99


@pytest.mark.slow
def test_recall_precision_against_per_pixel_ray_cast_footprint() -> None:
    # Off-axis pixels resolve smaller areas (cos^3): a face cut by the frame is sharpest at the
    # frame edge, which the map samples where the face's edges cross it.
    recall, precision = _agreement("footprint", 3)
    assert recall >= 0.99 and precision >= 0.99


def test_in_flight_frames_count_at_their_blurred_resolution(paper_cave: Cave) -> None:
    pos = robots_on_floor(paper_cave, np.array([50.0]), np.zeros(1))
    pos[:, 2] += 1.0  # mid-hop, 1 m up
    rest = CoverageMap(paper_cave, max_res_mm2_per_px=20.0)
    fly = CoverageMap(paper_cave, max_res_mm2_per_px=20.0)
    rest.capture_in_flight(pos, np.zeros((1, 3)), 10.0, 7, yaw_rad=0.0, turret_heading_rad=1.0)
    turret, top = fly.capture_in_flight(
        pos, [[1.0, 0.0, 0.0]], 10.0, 7, yaw_rad=0.0, turret_heading_rad=1.0
    )
    assert turret.n_images == 1 and top.n_images == 1
    both = np.isfinite(fly.best_res_mm2_per_px) & np.isfinite(rest.best_res_mm2_per_px)
    assert both.sum() > 50
    ratio = fly.best_res_mm2_per_px[both] / rest.best_res_mm2_per_px[both]
    assert np.all(ratio >= 1.0 - 1e-12) and np.median(ratio) > 1.5
    # Blur pushes faces past the 20 mm^2/px limit: fewer are mapped at all.
    assert np.isfinite(fly.best_res_mm2_per_px).sum() < np.isfinite(rest.best_res_mm2_per_px).sum()
    assert set(np.unique(fly.robot[np.isfinite(fly.best_res_mm2_per_px)])) == {7}
