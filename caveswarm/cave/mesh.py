"""Free-space meshes: swept tubes, the skylight shaft, boulders, and their manifold union.

Every solid here is a closed, consistently wound triangle mesh with outward normals (pointing
from the free space into the rock), as plain (vertices, faces) arrays; `manifold3d` joins them.
"""

from __future__ import annotations

import manifold3d as m3d
import numpy as np


def sweep_tube(
    rings: np.ndarray, cap_start: np.ndarray, cap_end: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Close a stack of rings (K, M, 3) into a tube with fan caps at both ends.

    Rings must be ordered counter-clockwise when seen looking along the passage, so the side
    faces below face outward. Returns (vertices (K*M+2, 3), faces (2*M*K, 3)).
    """
    k, m, _ = rings.shape
    i = np.arange(k - 1)[:, None]
    j = np.arange(m)[None, :]
    j1 = (j + 1) % m
    a0, a1 = i * m + j, i * m + j1
    b0, b1 = (i + 1) * m + j, (i + 1) * m + j1
    sides = np.concatenate(
        [np.stack([a0, a1, b1], -1).reshape(-1, 3), np.stack([a0, b1, b0], -1).reshape(-1, 3)]
    )
    c0, c1 = k * m, k * m + 1
    jj = np.arange(m)
    start = np.stack([np.full(m, c0), (jj + 1) % m, jj], -1)
    last = (k - 1) * m
    end = np.stack([np.full(m, c1), last + jj, last + (jj + 1) % m], -1)
    vertices = np.concatenate([rings.reshape(-1, 3), cap_start[None], cap_end[None]])
    return vertices, np.concatenate([sides, start, end]).astype(np.int64)


def cylinder(
    centre_xy: np.ndarray, radius_m: float, z0: float, z1: float, n_around: int, dz_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Vertical closed cylinder from z0 to z1, with rings about `dz_m` apart (for even faces)."""
    n_rings = max(2, int(np.ceil((z1 - z0) / dz_m)) + 1)
    a = np.arange(n_around) * (2.0 * np.pi / n_around)
    z = np.linspace(z0, z1, n_rings)
    rings = np.empty((n_rings, n_around, 3))
    rings[..., 0] = centre_xy[0] + radius_m * np.cos(a)[None, :]
    rings[..., 1] = centre_xy[1] + radius_m * np.sin(a)[None, :]
    rings[..., 2] = z[:, None]
    # Seen from below (looking along +z) these rings run counter-clockwise: sweep_tube's order.
    return sweep_tube(rings, np.array([*centre_xy, z0]), np.array([*centre_xy, z1]))


def icosphere_unit() -> tuple[np.ndarray, np.ndarray]:
    """A once-subdivided icosahedron on the unit sphere (42 vertices, 80 outward faces)."""
    p = (1.0 + 5.0**0.5) / 2.0
    v = np.array(
        [
            [-1, p, 0],
            [1, p, 0],
            [-1, -p, 0],
            [1, -p, 0],
            [0, -1, p],
            [0, 1, p],
            [0, -1, -p],
            [0, 1, -p],
            [p, 0, -1],
            [p, 0, 1],
            [-p, 0, -1],
            [-p, 0, 1],
        ],
        dtype=float,
    )
    f = np.array(
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ]
    )
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(edges, axis=0, return_inverse=True)
    mids = len(v) + inv.reshape(3, -1).T  # midpoints of edges (01, 12, 20) per face
    v = np.concatenate([v, 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = mids[:, 0], mids[:, 1], mids[:, 2]
    faces = np.concatenate(
        [
            np.stack([a, ab, ca], -1),
            np.stack([b, bc, ab], -1),
            np.stack([c, ca, bc], -1),
            np.stack([ab, bc, ca], -1),
        ]
    )
    return v, faces


def to_manifold(vertices: np.ndarray, faces: np.ndarray) -> m3d.Manifold:
    solid = m3d.Manifold(
        m3d.Mesh(
            vert_properties=np.ascontiguousarray(vertices, np.float32),
            tri_verts=np.ascontiguousarray(faces, np.uint32),
        )
    )
    if solid.status() != m3d.Error.NoError:
        raise RuntimeError(f"internal: a generated solid is not manifold ({solid.status()})")
    return solid


def free_space(
    solids: list[tuple[np.ndarray, np.ndarray]], holes: list[tuple[np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    """Union of `solids` minus the union of `holes`, as (vertices float64, faces int64)."""
    union = m3d.Manifold.batch_boolean([to_manifold(*s) for s in solids], m3d.OpType.Add)
    if holes:
        rubble = m3d.Manifold.batch_boolean([to_manifold(*h) for h in holes], m3d.OpType.Add)
        union = union - rubble
    out = union.to_mesh()
    if union.status() != m3d.Error.NoError or len(out.tri_verts) == 0:
        raise RuntimeError(f"internal: free-space union failed ({union.status()})")
    return np.asarray(out.vert_properties[:, :3], np.float64), np.asarray(out.tri_verts, np.int64)
