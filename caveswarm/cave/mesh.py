"""Free-space meshes: swept tubes, the skylight shaft, boulders, and their manifold union.

Every solid here is a closed, consistently wound triangle mesh with outward normals (pointing
from the free space into the rock), as plain (vertices, faces) arrays; `manifold3d` joins them,
and `refine_edges` then bisects whatever is still coarser than the spec's sampling (fan caps,
shaft floor, any face the boolean merged), so the mesh's resolution is the generator's guarantee
and not the boolean library's.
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
    """A solid for the boolean, each triangle its own face.

    A distinct `face_id` per triangle is manifold3d's documented way to keep every input edge:
    its simplification never merges triangles of different face ids. Without it manifold3d 4
    merges the coplanar strips of a straight tube into slabs as long as the tube.
    """
    solid = m3d.Manifold(
        m3d.Mesh(
            vert_properties=np.ascontiguousarray(vertices, np.float32),
            tri_verts=np.ascontiguousarray(faces, np.uint32),
            face_id=np.arange(len(faces), dtype=np.uint32),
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


# Rounds of bisection before `refine_edges` gives up (a safety net: each round halves the longest
# edge of every face above the bound, so a few dozen rounds cover any mesh the union can make).
_MAX_ROUNDS = 200


def refine_edges(
    vertices: np.ndarray, faces: np.ndarray, max_edge_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bisect faces until no edge is longer than `max_edge_m` (m): longest-edge bisection.

    Each round marks the longest edge of every face that has an edge above the bound, then closes
    the marking (a face with a marked edge gets its own longest edge marked too, until nothing
    changes: Rivara's conforming closure), and splits every marked edge at its midpoint. A face
    is always cut first through the midpoint of its longest edge and the opposite vertex, then
    its halves through the midpoints of their other marked edges, so angles stay bounded away
    from zero (Rivara 1984) and a long slab ends in near-isotropic faces, not slivers. A midpoint
    is shared by both faces of its edge, so a closed mesh stays closed (no T-junctions) and keeps
    its winding. Faces with no marked edge keep their vertices and order. Deterministic.
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    sq = _edge_sq(v, f)
    for _ in range(_MAX_ROUNDS):
        cand = np.flatnonzero(sq.max(axis=1) > max_edge_m**2)
        if cand.size == 0:
            return v, f
        fc = f[cand]
        longest = np.argmax(sq[cand], axis=1)
        lo, hi = np.minimum(fc, np.roll(fc, -1, axis=1)), np.maximum(fc, np.roll(fc, -1, axis=1))
        keys = lo * len(v) + hi  # undirected edge (cand, 3)
        own = np.take_along_axis(keys, longest[:, None], axis=1)[:, 0]
        marked = np.unique(own)
        while True:
            hit = np.isin(keys, marked)
            grown = np.union1d(marked, own[hit.any(axis=1)])
            if grown.size == marked.size:
                break
            marked = grown
        involved = np.flatnonzero(hit.any(axis=1))
        mid = np.full((involved.size, 3), -1, np.int64)
        pos = np.searchsorted(marked, keys[involved])
        mid[hit[involved]] = len(v) + pos[hit[involved]]
        v = np.concatenate([v, 0.5 * (v[marked // len(v)] + v[marked % len(v)])])
        children = _bisect(fc[involved], longest[involved], mid)
        f = np.concatenate([np.delete(f, cand[involved], axis=0), children])
        sq = np.concatenate([np.delete(sq, cand[involved], axis=0), _edge_sq(v, children)])
    raise RuntimeError(f"internal: edges still longer than {max_edge_m} m after refinement")


def _edge_sq(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Squared edge lengths (F, 3) (m^2); edge k runs from corner k to corner k + 1."""
    return np.sum((v[f[:, [1, 2, 0]]] - v[f]) ** 2, axis=2)


def _bisect(fs: np.ndarray, longest: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """Children of faces `fs` (n, 3) whose longest edge is `longest` (n,), with the midpoints
    `mid` (n, 3) of their marked edges (-1 where unmarked; the longest is always marked)."""
    order = (longest[:, None] + np.arange(3)[None, :]) % 3  # rotate: the longest edge is ab
    a, b, c = np.take_along_axis(fs, order, axis=1).T
    m0, m1, m2 = np.take_along_axis(mid, order, axis=1).T  # midpoints of ab, bc, ca
    # First cut: (a, m0, c) and (m0, b, c); then each half through its own marked edge.
    left, right = m2 >= 0, m1 >= 0
    out = [
        np.stack([a, m0, c], -1)[~left],
        np.stack([a, m0, m2], -1)[left],
        np.stack([m2, m0, c], -1)[left],
        np.stack([m0, b, c], -1)[~right],
        np.stack([m0, b, m1], -1)[right],
        np.stack([m0, m1, c], -1)[right],
    ]
    return np.concatenate(out)
