"""`generate(spec, seed) -> Cave`: lay out passages, sweep them into meshes, join into one solid."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from caveswarm.cave.cave import Cave
from caveswarm.cave.centerline import Passage, clear_prefix, meander_heading, trace
from caveswarm.cave.mesh import cylinder, free_space, icosphere_unit, refine_edges, sweep_tube
from caveswarm.cave.section import (
    roughness_field,
    section_centre_height,
    section_normals,
    section_profile,
)
from caveswarm.cave.spec import CaveSpec

# Named random streams (SeedSequence children, in this order): adding a stream at the end never
# changes what the others draw, so old seeds keep their caves.
_STREAMS = ("main_meander", "branches", "roughness", "boulders")
# A fixed salt keeps cave streams apart from any other subsystem seeded with the same integer.
_SALT = 0xCA7E


def _streams(seed: int) -> dict[str, np.random.Generator]:
    children = np.random.SeedSequence([_SALT, int(seed)]).spawn(len(_STREAMS))
    return {name: np.random.default_rng(c) for name, c in zip(_STREAMS, children, strict=True)}


def _stations(s0: float, s1: float, step: float) -> np.ndarray:
    """Stations on the grid of multiples of `step` covering [s0, s1] (so 0 is on the grid)."""
    return step * np.arange(np.floor(s0 / step), np.ceil(s1 / step) + 1.0)


def _end_pad(spec: CaveSpec) -> int:
    """Samples by which the tube runs past the ends of its centreline, so the centreline keeps the
    robot's clearance from the end caps."""
    return (
        int(np.ceil((spec.robot_clearance_m + spec.roughness_amp_m + 0.1) / spec.station_step_m))
        + 1
    )


def _cut(p: Passage, start: int, stop: int) -> Passage:
    arrays = ("station_m", "floor", "points", "tangent", "normal", "width_m", "height_m")
    return Passage(
        *(getattr(p, f)[start:stop] for f in arrays),
        parent=p.parent,
        junction_station_m=p.junction_station_m,
    )


def _main_passage(spec: CaveSpec, rng: np.random.Generator) -> Passage:
    # The tube starts a little behind the skylight so the shaft opens fully into it.
    pad = _end_pad(spec) * spec.station_step_m
    s0 = -(max(spec.skylight_radius_m, 0.5 * spec.width_m) + 1.0)
    s = _stations(s0 - pad, spec.length_m + pad, spec.station_step_m)
    theta = meander_heading(
        s, spec.sinuosity, spec.min_bend_radius_m, spec.meander_wavelength_m, rng
    )
    zc = section_centre_height(spec.height_m, spec.width_m, spec.floor_fraction, spec.roof_exponent)
    return trace(s, theta, np.zeros(2), 0.0, 0.0, spec.grade, spec.width_m, spec.height_m, zc)


def _branches(spec: CaveSpec, main: Passage, rng: np.random.Generator) -> list[Passage]:
    """Side passages leaving the main tube at spread-out junctions, alternating sides.

    A branch is truncated where it would come closer to another passage than their half widths
    plus a margin, and dropped if what remains is shorter than five of its widths.
    """
    if spec.n_branches == 0:
        return []
    w_b, h_b = spec.branch_scale * spec.width_m, spec.branch_scale * spec.height_m
    zc_b = section_centre_height(h_b, w_b, spec.floor_fraction, spec.roof_exponent)
    lo = spec.skylight_radius_m + 3.0 * spec.width_m
    hi = spec.length_m - 3.0 * spec.width_m
    if hi <= lo:
        return []
    edges = np.linspace(lo, hi, spec.n_branches + 1)
    margin = 2.0 * spec.roughness_amp_m + 1.0
    laid: list[tuple[cKDTree, float]] = [(cKDTree(main.floor[:, :2]), 0.5 * spec.width_m)]
    out: list[Passage] = []
    for k in range(spec.n_branches):
        for _attempt in range(6):
            sj = rng.uniform(edges[k], edges[k + 1])
            side = rng.choice([-1.0, 1.0])
            angle = side * np.deg2rad(rng.uniform(35.0, 65.0))
            ij = int(np.argmin(np.abs(main.station_m - sj)))
            base = np.arctan2(main.tangent[ij, 1], main.tangent[ij, 0]) + angle
            s = _stations(0.0, spec.branch_length_m, spec.station_step_m)
            wiggle = meander_heading(
                s,
                min(spec.sinuosity, 1.15),
                spec.min_bend_radius_m,
                spec.meander_wavelength_m,
                rng,
                cap_rad=np.deg2rad(40.0),
            )
            p = trace(
                s,
                base + wiggle,
                main.floor[ij, :2],
                0.0,
                float(main.floor[ij, 2]),
                spec.grade,
                w_b,
                h_b,
                zc_b,
                parent=0,
                junction_station_m=float(main.station_m[ij]),
            )
            skip = int(np.ceil((spec.width_m + w_b) / spec.station_step_m))
            keep = clear_prefix(p.floor[:, :2], skip, laid, 0.5 * w_b, margin)
            keep -= int(np.ceil(w_b / spec.station_step_m))  # the end cap needs room too
            if keep * spec.station_step_m >= 5.0 * w_b:
                p = _cut(p, 0, keep)
                out.append(p)
                laid.append((cKDTree(p.floor[:, :2]), 0.5 * w_b))
                break
    return out


def _tube_rings(
    p: Passage, spec: CaveSpec, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, h = float(p.width_m[0]), float(p.height_m[0])
    m = spec.ring_vertices
    y, z = section_profile(w, h, spec.floor_fraction, spec.roof_exponent, m)
    nrm = section_normals(y, z)
    perimeter = float(np.sum(np.hypot(np.diff(y, append=y[0]), np.diff(z, append=z[0]))))
    bump = roughness_field(
        p.station_m, m, perimeter, spec.roughness_amp_m, spec.roughness_wavelength_m, rng
    )
    bump *= np.where(z < 1e-9, 0.3, 1.0)[None, :]  # lava floors are smoother than walls
    yy = y[None, :] + bump * nrm[None, :, 0]
    zz = z[None, :] + bump * nrm[None, :, 1]
    rings = p.floor[:, None, :] + yy[..., None] * p.normal[:, None, :]
    rings[..., 2] += zz
    zc = float(p.points[0, 2] - p.floor[0, 2])
    return rings, p.floor[0] + [0.0, 0.0, zc], p.floor[-1] + [0.0, 0.0, zc]


def _boulders(spec: CaveSpec, passages: list[Passage], rng: np.random.Generator) -> np.ndarray:
    """Breakdown boulders (B, 4: x, y, z, r), partly sunk in the floor, clear of the centreline."""
    total = sum(p.length_m for p in passages)
    n = int(round(spec.boulders_per_100m * total / 100.0))
    if n == 0:
        return np.zeros((0, 4))
    lengths = np.array([p.length_m for p in passages])
    n_try = 4 * n + 16
    which = rng.choice(len(passages), size=n_try, p=lengths / lengths.sum())
    u = rng.uniform(0.0, 1.0, n_try)
    lateral = rng.uniform(-0.5, 0.5, n_try)
    radius = rng.uniform(spec.boulder_radius_min_m, spec.boulder_radius_max_m, n_try)
    sink = rng.uniform(-0.4, 0.2, n_try)
    centre = np.empty((n_try, 3))
    ok = np.ones(n_try, dtype=bool)
    for k, p in enumerate(passages):
        sel = which == k
        i = np.minimum((u[sel] * (len(p.station_m) - 1)).astype(int), len(p.station_m) - 1)
        half_floor = 0.5 * spec.floor_fraction * p.width_m[i]
        centre[sel] = p.floor[i] + (lateral[sel] * 2.0 * half_floor)[:, None] * p.normal[i]
        centre[sel, 2] += sink[sel] * radius[sel]
        # Keep the robot's corridor along the centreline open: the boulder may not come within
        # the robot clearance (plus roughness) of the centreline point at its station.
        gap = np.linalg.norm(centre[sel] - p.points[i], axis=1) - radius[sel]
        ok[sel] = gap >= spec.robot_clearance_m + spec.roughness_amp_m + 0.05
        if k == 0:  # the foot of the shaft, where robots arrive and Base 1 stands, stays clear
            ok[sel] &= p.station_m[i] > spec.skylight_radius_m + 2.0
        ok[sel] &= (i > 2) & (i < len(p.station_m) - 3)
    keep = np.flatnonzero(ok)[:n]
    return np.concatenate([centre[keep], radius[keep, None]], axis=1)


def generate(spec: CaveSpec, seed: int = 0) -> Cave:
    """Generate the cave of `spec` for `seed`: same spec and seed give byte-identical arrays."""
    rng = _streams(seed)
    main = _main_passage(spec, rng["main_meander"])
    tubes = [main, *_branches(spec, main, rng["branches"])]
    solids = []
    for p in tubes:
        rings, c0, c1 = _tube_rings(p, spec, rng["roughness"])
        solids.append(sweep_tube(rings, c0, c1))
    # The centrelines handed on stop short of the end caps (the tubes overrun them).
    pad = _end_pad(spec)
    passages = [_cut(p, pad if p.parent is None else 0, len(p.station_m) - pad) for p in tubes]
    shaft_floor = 0.05 * spec.height_m
    solids.append(
        cylinder(
            np.zeros(2),
            spec.skylight_radius_m,
            shaft_floor,
            spec.skylight_depth_m,
            max(32, spec.ring_vertices),
            dz_m=max(spec.station_step_m, spec.skylight_depth_m / 64.0),
        )
    )
    boulders = _boulders(spec, passages, rng["boulders"])
    unit_v, unit_f = icosphere_unit()
    holes = [(b[:3] + b[3] * unit_v, unit_f) for b in boulders]
    vertices, faces = refine_edges(*free_space(solids, holes), spec.max_edge_m)
    return Cave.assemble(spec, seed, vertices, faces, passages, boulders)
