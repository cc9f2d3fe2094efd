"""The coverage map refuses a mesh too coarse for its camera range (a loaded .glb, or the slabs
a boolean library leaves when it merges coplanar faces), and accepts every generated preset."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from caveswarm.cave import Cave
from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.mapping.camera import CameraModel
from caveswarm.mapping.coverage import MAX_EDGE_OF_RANGE, CoverageMap, face_edge_limit_m
from tests.conftest import cached_cave

# Resolutions (mm^2/px) each preset's cave is mapped at in what ships: its scenarios and, for
# the paper tube, Table 4's finest row; 80 (the map's default) for every preset.
SCENARIO_FILES = ("paper_250m", "paper_1km", "earth_analogue", "mars_pavonis", "moon_marius")
TABLE4_FINEST = 5.0
ROOT = Path(__file__).resolve().parents[2]


def _longest_edges(mesh: trimesh.Trimesh) -> np.ndarray:
    tri = np.asarray(mesh.triangles)
    return np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)


def _with_mesh(cave: Cave, vertices: np.ndarray, faces: np.ndarray) -> Cave:
    """The same cave (spec, passages, bases) with another mesh, as a loaded file would give."""
    return Cave.assemble(cave.spec, cave.seed, vertices, faces, cave.passages, cave.boulders)


def _slab_tube(length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A 4 m x 3 m box tube of 12 triangles, normals into the rock (outward of the box)."""
    box = trimesh.creation.box(extents=(length_m, 4.0, 3.0))
    box.apply_translation((0.5 * length_m, 0.0, 1.5))
    return np.asarray(box.vertices), np.asarray(box.faces)


def test_limit_is_half_the_camera_range():
    cam = CameraModel()
    for r in (5.0, 20.0, 80.0):
        assert face_edge_limit_m(cam, r) == pytest.approx(MAX_EDGE_OF_RANGE * cam.range_m(r))
    assert face_edge_limit_m(cam, 5.0) == pytest.approx(0.98, abs=0.005)


def test_a_mesh_of_slabs_is_refused_in_one_line_that_says_what_to_do(paper_cave):
    coarse = _with_mesh(paper_cave, *_slab_tube(250.0))
    with pytest.raises(ConfigError) as err:
        CoverageMap(coarse, max_res_mm2_per_px=20.0)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("cave.mesh = ")
    assert "12 of 12 faces" in msg and "longest 250" in msg
    assert "station_step_m" in msg and "ring_vertices" in msg and "subdivide_to_size" in msg


def test_the_advice_works_and_the_limit_is_the_edge(paper_cave):
    """Subdividing as the message says makes the mesh acceptable; one edge over the limit is
    refused, and the limit depends on the map's resolution."""
    cam = CameraModel()
    limit = face_edge_limit_m(cam, 20.0)
    with pytest.raises(ConfigError) as err:
        CoverageMap(_with_mesh(paper_cave, *_slab_tube(60.0)), max_res_mm2_per_px=20.0)
    advice = float(re.search(r"max_edge=([0-9.]+)\)", str(err.value)).group(1))
    assert advice <= limit
    v, f = trimesh.remesh.subdivide_to_size(*_slab_tube(60.0), max_edge=advice)
    fine = _with_mesh(paper_cave, v, f)
    assert _longest_edges(fine.mesh).max() <= limit
    CoverageMap(fine, max_res_mm2_per_px=20.0)
    # The same mesh at a finer resolution (a shorter camera range) is too coarse.
    with pytest.raises(ConfigError, match="at 5 mm\\^2/px"):
        CoverageMap(fine, max_res_mm2_per_px=5.0)
    # One face stretched just past the limit is enough.
    v2 = v.copy()
    e = _longest_edges(fine.mesh)
    k = int(np.argmax(e))
    a, b = f[k][:2]
    v2[b] = v2[a] + (v2[b] - v2[a]) * (1.01 * limit / np.linalg.norm(v2[b] - v2[a]))
    stretched = _with_mesh(paper_cave, v2, f)
    assert _longest_edges(stretched.mesh).max() > limit
    with pytest.raises(ConfigError, match="faces with edges over"):
        CoverageMap(stretched, max_res_mm2_per_px=20.0)


def _shipped_cases() -> list[tuple[str, tuple[tuple[str, object], ...], float]]:
    """(preset, cave overrides, resolution) of every shipped scenario, of Table 4's finest row,
    and of every preset at the map's default 80 mm^2/px."""
    from caveswarm.cave.spec import PRESETS

    cases = {(name, (), 80.0) for name in PRESETS} | {("paper", (), TABLE4_FINEST)}
    for name in SCENARIO_FILES:
        s = Scenario.load(ROOT / "scenarios" / f"{name}.toml")
        over = {k: v for k, v in s.cave.overrides().items() if k != "length_m"}
        cases.add((s.cave.preset, tuple(sorted(over.items())), s.mission.resolution_mm2_per_px))
    return sorted(cases)


@pytest.mark.parametrize("name, overrides, res", _shipped_cases())
def test_every_generated_preset_is_accepted(name, overrides, res):
    """Face sizes do not depend on the length, so 150 m of each cave stands for all of it."""
    cave = cached_cave(name, 0, length_m=150.0, **dict(overrides))
    cov = CoverageMap(cave, max_res_mm2_per_px=res)
    assert _longest_edges(cave.mesh).max() <= cov.max_edge_m
