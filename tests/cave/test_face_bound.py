"""The mesh's resolution is the generator's guarantee: no edge longer than `CaveSpec.max_edge_m`,
whatever the boolean library leaves (manifold3d 3.x keeps the swept triangles, 4.x merges
coplanar ones unless told not to)."""

from __future__ import annotations

import manifold3d as m3d
import numpy as np
import pytest
import trimesh

from caveswarm.cave import PRESETS, preset
from caveswarm.cave.mesh import cylinder, refine_edges
from tests.conftest import cached_cave


def _box(lx: float, ly: float, lz: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed box of 12 triangles, outward normals: long thin slabs like a merged union's."""
    box = trimesh.creation.box(extents=[lx, ly, lz])
    return np.asarray(box.vertices, np.float64), np.asarray(box.faces, np.int64)


def _check_closed_and_bounded(v, f, bound, volume):
    mesh = trimesh.Trimesh(v, f, process=False)
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    assert (counts == 2).all(), "refinement must not leave T-junctions or holes"
    assert mesh.is_winding_consistent and mesh.volume == pytest.approx(volume, rel=1e-12)
    e = mesh.edges_sorted
    assert np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).max() <= bound
    return mesh


def test_refinement_bounds_a_slab_and_keeps_it_closed():
    v, f = _box(250.0, 4.0, 3.0)
    bound = 0.7
    rv, rf = refine_edges(v, f, bound)
    mesh = _check_closed_and_bounded(rv, rf, bound, 250.0 * 4.0 * 3.0)
    # Longest-edge bisection keeps every angle at least half the smallest angle it started
    # from (Rivara 1984), so it never makes slivers worse than its input's.
    assert _min_angle(rv, rf) >= 0.5 * _min_angle(v, f)
    # About as many faces as the area needs at that shape, not orders of magnitude more.
    assert len(rf) < 4 * mesh.area / (0.5 * bound * bound * np.sin(_min_angle(rv, rf)))


def _min_angle(v, f):
    return trimesh.Trimesh(v, f, process=False).face_angles.min()


def test_refinement_leaves_fine_faces_alone_and_is_deterministic():
    v, f = cylinder(np.zeros(2), 1.0, 0.0, 5.0, 32, 0.25)
    rv, rf = refine_edges(v, f, 10.0)
    np.testing.assert_array_equal(rf, f)
    a, b = refine_edges(v, f, 0.2), refine_edges(v, f, 0.2)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    _check_closed_and_bounded(*a, 0.2, trimesh.Trimesh(v, f, process=False).volume)


def test_refinement_repairs_a_union_that_merged_coplanar_faces():
    """Whatever the library's union does to a straight tube (here: merged on purpose by passing
    no face ids), refinement restores the bound on a closed mesh."""
    boxes = [m3d.Manifold.cube([250.0, 4.0, 3.0]), m3d.Manifold.cube([3.0, 3.0, 12.0])]
    union = m3d.Manifold.batch_boolean(boxes, m3d.OpType.Add)
    out = union.to_mesh()
    v, f = np.asarray(out.vert_properties[:, :3], np.float64), np.asarray(out.tri_verts, np.int64)
    volume = trimesh.Trimesh(v, f, process=False).volume
    rv, rf = refine_edges(v, f, 0.7)
    _check_closed_and_bounded(rv, rf, 0.7, volume)


@pytest.mark.parametrize("name", [n for n in PRESETS if n != "kazumura"])
def test_every_preset_respects_its_bound(name):
    spec = preset(name)
    cave = cached_cave(name, 1, length_m=min(spec.length_m, 600.0))
    e = cave.mesh.edges_unique
    longest = np.linalg.norm(cave.mesh.vertices[e[:, 0]] - cave.mesh.vertices[e[:, 1]], axis=1)
    assert longest.max() <= spec.max_edge_m * (1 + 1e-9)
    # The bound is the sampling's own scale: a ring cell's diagonal, with 25 % slack.
    assert spec.max_edge_m == pytest.approx(
        1.25 * np.hypot(spec.station_step_m, spec.ring_spacing_m)
    )


def test_paper_tube_keeps_its_swept_resolution(paper_cave):
    """The 250 m paper tube has about 50 k faces (its 48-vertex rings every 0.5 m), not the few
    hundred slabs a coplanar-merging union leaves."""
    ring_faces = 2 * 48 * 250.0 / 0.5
    assert 0.9 * ring_faces < len(paper_cave.mesh.faces) < 1.3 * ring_faces
