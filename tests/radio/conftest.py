"""Shared fixtures for the radio tests: small occluders built from boxes, and real caves."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from caveswarm.cave.rays import RayCaster


class BoxOccluder:
    """Line of sight blocked by solid axis-aligned boxes (embree through the cave's RayCaster)."""

    def __init__(self, boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]]):
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
        meshes = []
        for lo, hi in self.boxes:
            m = trimesh.creation.box(extents=hi - lo)
            m.apply_translation(0.5 * (lo + hi))
            meshes.append(m)
        mesh = trimesh.util.concatenate(meshes)
        self.rays = RayCaster(np.asarray(mesh.vertices), np.asarray(mesh.faces), backend="embree")

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.rays.occluded(a, b)

    def occluded_exact(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Slab test of one segment against every box: the brute-force reference."""
        d = b - a
        for lo, hi in self.boxes:
            t0, t1 = 0.0, 1.0
            hit = True
            for k in range(3):
                if abs(d[k]) < 1e-15:
                    if a[k] < lo[k] or a[k] > hi[k]:
                        hit = False
                        break
                    continue
                ta, tb = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
                t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
                if t0 > t1:
                    hit = False
                    break
            if hit:
                return True
        return False


class NoWalls:
    """Open space: nothing is ever occluded."""

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.zeros(np.asarray(a).reshape(-1, 3).shape[0], bool)


@pytest.fixture(scope="session")
def box_occluder() -> type[BoxOccluder]:
    return BoxOccluder


@pytest.fixture(scope="session")
def no_walls() -> NoWalls:
    return NoWalls()


@pytest.fixture(scope="session")
def corner() -> BoxOccluder:
    """The rock inside an L-shaped bend: x in [0, 36], y in [2, 40] (passages along x, then y)."""
    return BoxOccluder([((0.0, 2.0, -1.0), (36.0, 40.0, 4.0))])


@pytest.fixture(scope="session")
def paper_cave_1km():
    from caveswarm.cave import generate, preset

    return generate(preset("paper", length_m=1000.0), seed=7)


@pytest.fixture(scope="session")
def sinuous_cave():
    from caveswarm.cave import generate, preset

    return generate(preset("paper", length_m=600.0, sinuosity=1.4, min_bend_radius_m=8.0), seed=11)
