"""Guarantees of the generator: one watertight manifold, clear centrelines, determinism."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from caveswarm.cave import PRESETS, generate, preset
from tests.conftest import cached_cave


def _mesh_digest(cave) -> str:
    return hashlib.sha256(cave.mesh.vertices.tobytes() + cave.mesh.faces.tobytes()).hexdigest()


def check_guarantees(cave) -> None:
    mesh = cave.mesh
    edges = mesh.edges_sorted
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all(), "every edge must be shared by exactly two faces"
    assert mesh.is_winding_consistent
    assert mesh.volume > 0
    assert mesh.body_count == 1, "the free space must be one connected component"
    longest = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
    assert longest.max() <= cave.spec.max_edge_m * (1 + 1e-9), "faces coarser than the spec's bound"
    pts = np.concatenate([p.points for p in cave.passages])
    clearance = cave.clearance(pts)
    assert clearance.min() >= cave.spec.robot_clearance_m - 1e-6
    assert cave.contains(np.stack([cave.base0, cave.base1])).all()
    assert not cave.occluded(cave.base0[None], cave.base1[None])[0]


def test_rich_cave_guarantees(rich_cave):
    check_guarantees(rich_cave)
    assert len(rich_cave.passages) == 3
    assert len(rich_cave.boulders) > 0


@pytest.mark.parametrize("name", [n for n in PRESETS if n != "kazumura"])
def test_every_preset_generates_and_holds(name):
    length = min(float(PRESETS[name]["length_m"]), 600.0)
    check_guarantees(cached_cave(name, 1, length_m=length))


@pytest.mark.slow
def test_kazumura_full_length():
    cave = generate(preset("kazumura"), 0)
    assert cave.passages[0].station_m[-1] >= 65_500.0
    assert cave.mesh.body_count == 1
    pts = np.concatenate([p.points for p in cave.passages])
    assert cave.clearance(pts).min() >= cave.spec.robot_clearance_m - 1e-6


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31 - 1),
    width=st.floats(1.5, 12.0),
    aspect=st.floats(0.5, 1.2),
    sinuosity=st.floats(1.0, 1.3),
    rough=st.floats(0.0, 0.2),
    branches=st.integers(0, 3),
    boulders=st.floats(0.0, 10.0),
    floor_fraction=st.floats(0.0, 0.9),
    roof=st.floats(1.5, 4.0),
)
def test_guarantees_over_random_specs(
    seed, width, aspect, sinuosity, rough, branches, boulders, floor_fraction, roof
):
    # Branches (0.7 of the size) must still fit the robot: the spec asks 2 (clearance +
    # roughness) + 0.1 m, with the robot's clearance 0.15 + 0.05 m.
    height = max(width * aspect, (2.0 * (0.2 + rough) + 0.1) / 0.7 + 1e-6)
    spec = preset(
        "paper",
        length_m=150.0,
        width_m=width,
        height_m=height,
        sinuosity=sinuosity,
        min_bend_radius_m=1.5 * width + rough,
        meander_wavelength_m=max(60.0, 6 * width),
        roughness_amp_m=rough,
        n_branches=branches,
        branch_length_m=max(40.0, 6 * width),
        boulders_per_100m=boulders,
        floor_fraction=floor_fraction,
        roof_exponent=roof,
        skylight_depth_m=height + 5.0,
        station_step_m=0.5,
        ring_vertices=24,
    )
    check_guarantees(generate(spec, seed))


DETERMINISM_SPEC = dict(length_m=120.0, sinuosity=1.1, min_bend_radius_m=10.0,
                        meander_wavelength_m=60.0, roughness_amp_m=0.1, n_branches=1,
                        branch_length_m=40.0, boulders_per_100m=10.0)


def test_same_seed_same_bytes_and_other_seeds_differ():
    spec = preset("paper", **DETERMINISM_SPEC)
    a, b, c = generate(spec, 5), generate(spec, 5), generate(spec, 6)
    assert _mesh_digest(a) == _mesh_digest(b)
    assert _mesh_digest(a) != _mesh_digest(c)
    np.testing.assert_array_equal(a.boulders, b.boulders)


def test_same_bytes_in_another_process():
    code = ("import hashlib; from caveswarm.cave import generate, preset;"
            f"c = generate(preset('paper', **{DETERMINISM_SPEC!r}), 5);"
            "print(hashlib.sha256(c.mesh.vertices.tobytes() + c.mesh.faces.tobytes()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == _mesh_digest(generate(preset("paper", **DETERMINISM_SPEC), 5))


def test_straight_paper_tube_dimensions(paper_cave):
    p = paper_cave.passages[0]
    assert p.station_m[0] < 0.0 and p.station_m[-1] == pytest.approx(250.0)
    np.testing.assert_allclose(p.floor[:, 1], 0.0, atol=1e-9)  # sinuosity 1: straight
    xy = np.array([[50.0, 0.0], [120.0, 1.0]])
    np.testing.assert_allclose(paper_cave.floor_z(xy), [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(paper_cave.ceiling_z(xy[:1]), [3.0], atol=1e-3)
    section = trimesh.intersections.mesh_plane(paper_cave.mesh, [1, 0, 0], [100.0, 0, 0])
    ys = section[..., 1]
    assert ys.max() - ys.min() == pytest.approx(4.0, abs=0.01)


def test_sinuosity_is_met():
    cave = cached_cave(
        "paper",
        2,
        length_m=2000.0,
        sinuosity=1.2,
        min_bend_radius_m=20.0,
        meander_wavelength_m=200.0,
    )
    p = cave.passages[0]
    chord = np.linalg.norm(p.floor[-1, :2] - p.floor[0, :2])
    assert p.length_m / chord == pytest.approx(1.2, rel=0.03)
    heading = np.unwrap(np.arctan2(p.tangent[:, 1], p.tangent[:, 0]))
    curvature = np.abs(np.gradient(heading, p.station_m))
    assert curvature.max() <= 1.0 / 20.0 + 1e-6
