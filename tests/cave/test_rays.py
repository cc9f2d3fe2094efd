"""The ray backend: embree by default, and a fallback that is correct and says so loudly."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.cave import generate, preset
from caveswarm.cave.rays import RayCaster, _segment_rays, embree_available
from caveswarm.errors import BackendWarning


@pytest.fixture(scope="module")
def small_cave():
    return generate(preset("paper", length_m=20.0, ring_vertices=16, station_step_m=1.0,
                           boulders_per_100m=20.0, roughness_amp_m=0.05), 1)


def test_default_backend_is_embree(small_cave):
    assert embree_available()
    assert small_cave.ray_backend == "embree"


def test_fallback_warns_and_agrees_with_embree(small_cave):
    mesh = small_cave.mesh
    with pytest.warns(BackendWarning, match="40,000 times slower"):
        slow = RayCaster(mesh.vertices, mesh.faces, backend="trimesh")
    rng = np.random.default_rng(0)
    pts = np.concatenate([p.points for p in small_cave.passages])
    a = pts[rng.integers(0, len(pts), 200)] + rng.normal(0, 0.8, (200, 3))
    b = pts[rng.integers(0, len(pts), 200)] + rng.normal(0, 0.8, (200, 3))
    agree = slow.occluded(a, b) == small_cave.rays.occluded(a, b)
    assert agree.mean() > 0.99
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    dist_slow, face_slow = slow.first_hit(a, d)
    dist_fast, face_fast = small_cave.rays.first_hit(a, d)
    both = np.isfinite(dist_slow) & np.isfinite(dist_fast)
    assert (np.isfinite(dist_slow) == np.isfinite(dist_fast)).mean() > 0.99
    np.testing.assert_allclose(dist_slow[both], dist_fast[both], atol=1e-3)


def test_chunked_casts_give_the_single_casts_answers(small_cave, monkeypatch):
    """Batches beyond the chunk size are cast chunk by chunk, with the same answers as one
    cast (the chunks bound embree's temporaries, nothing else)."""
    import caveswarm.cave.rays as rays

    rng = np.random.default_rng(1)
    pts = np.concatenate([p.points for p in small_cave.passages])
    a = pts[rng.integers(0, len(pts), 50)] + rng.normal(0, 0.8, (50, 3))
    b = pts[rng.integers(0, len(pts), 50)] + rng.normal(0, 0.8, (50, 3))
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    caster = small_cave.rays
    whole = caster.occluded(a, b), *caster.first_hit(a, d)
    assert whole[0].any() and not whole[0].all()
    sizes = []

    class Spy:  # the scene, recording the size of each cast
        def __init__(self, scene):
            self.scene = scene

        def run(self, origins, *args, **kw):
            sizes.append(len(origins))
            return self.scene.run(origins, *args, **kw)

    monkeypatch.setattr(rays, "_CHUNK", 7)
    monkeypatch.setattr(caster, "_scene", Spy(caster._scene))
    chunked = caster.occluded(a, b), *caster.first_hit(a, d)
    assert max(sizes) == 7 and sum(sizes) == 2 * 50
    for got, want in zip(chunked, whole, strict=True):
        assert got.shape == want.shape and np.array_equal(got, want)


def test_segment_rays_match_numpy():
    rng = np.random.default_rng(4)
    a = rng.normal(0.0, 5.0, (500, 3))
    b = a + rng.normal(0.0, 2.0, (500, 3))
    b[:5] = a[:5] + 1e-6  # shorter than 2 eps: not cast
    shift = np.array([10.0, -3.0, 1.0])
    eps = 1e-4
    o32, u32, far32, live = _segment_rays(a, b, shift, eps)
    length = np.linalg.norm(b - a, axis=1)
    u = (b - a) / length[:, None]
    np.testing.assert_array_equal(live, length > 2 * eps)
    np.testing.assert_allclose(u32, u.astype(np.float32), rtol=1e-6)
    np.testing.assert_allclose(o32, (eps * u + a - shift).astype(np.float32), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(far32, (length - 2 * eps).astype(np.float32), rtol=1e-6, atol=1e-7)
