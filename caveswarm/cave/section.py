"""Lava-tube cross-sections: a flat floor under a superellipse arch, and wall roughness."""

from __future__ import annotations

import numpy as np


def section_centre_height(
    height_m: float, width_m: float, floor_fraction: float, roof_exponent: float
) -> float:
    """Height above the floor of the superellipse's centre: the section's widest level (m).

    The arch |y/a|^n + |(z - zc)/b|^n = 1 with a = width/2 meets the floor z = 0 at
    |y| = floor_fraction * a and peaks at z = height, which fixes zc and b.
    """
    q = (1.0 - floor_fraction**roof_exponent) ** (1.0 / roof_exponent)
    return q * height_m / (1.0 + q)


def section_profile(
    width_m: float, height_m: float, floor_fraction: float, roof_exponent: float, n_vertices: int
) -> tuple[np.ndarray, np.ndarray]:
    """Closed section polygon (y lateral, z up from the floor), counter-clockwise seen from +x.

    Vertex 0 is the floor centre; vertices are spaced evenly by arc length, so the floor gets
    its share of vertices and the mesh faces are of even size around the section.
    Returns (y, z), each (n_vertices,), in metres.
    """
    n = roof_exponent
    a = 0.5 * width_m
    zc = section_centre_height(height_m, width_m, floor_fraction, n)
    b = height_m - zc
    t0 = -np.arcsin(min((zc / b) ** (n / 2.0), 1.0))
    t = np.linspace(t0, np.pi - t0, 2049)
    c, s = np.cos(t), np.sin(t)
    arc_y = a * np.sign(c) * np.abs(c) ** (2.0 / n)
    arc_z = zc + b * np.sign(s) * np.abs(s) ** (2.0 / n)
    arc_z[0] = arc_z[-1] = 0.0
    half_floor = arc_y[0]
    floor_y = np.linspace(0.0, half_floor, 257)[:-1]
    back_y = np.linspace(arc_y[-1], 0.0, 257)[1:-1]
    y = np.concatenate([floor_y, arc_y, back_y])
    z = np.concatenate([np.zeros_like(floor_y), arc_z, np.zeros_like(back_y)])
    seg = np.hypot(np.diff(y, append=y[0]), np.diff(z, append=z[0]))
    u = np.concatenate([[0.0], np.cumsum(seg)])
    perimeter = u[-1]
    yy = np.append(y, y[0])
    zz = np.append(z, z[0])
    ut = np.arange(n_vertices) * (perimeter / n_vertices)
    return np.interp(ut, u, yy), np.interp(ut, u, zz)


def section_normals(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unit outward normals (ny, nz) at the vertices of a counter-clockwise closed polygon."""
    dy = np.roll(y, -1) - np.roll(y, 1)
    dz = np.roll(z, -1) - np.roll(z, 1)
    nrm = np.stack([dz, -dy], axis=-1)
    return nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)


def roughness_field(
    station_m: np.ndarray,
    n_vertices: int,
    perimeter_m: float,
    amp_m: float,
    wavelength_m: float,
    rng: np.random.Generator,
    n_modes: int = 8,
) -> np.ndarray:
    """Wall displacement (K, M) in metres, |d| <= amp_m, from a sum of random plane waves.

    Waves run over (station, arc length around the section) with wavelengths scattered around
    `wavelength_m`; the around-section wavenumbers are whole multiples of 2 pi / perimeter so the
    field closes seamlessly around the tube. Amplitudes are normalised by their sum, which bounds
    the displacement by `amp_m` everywhere (a guarantee the clearance checks rely on).
    """
    k = station_m.shape[0]
    if amp_m <= 0.0:
        return np.zeros((k, n_vertices))
    lam = wavelength_m * rng.uniform(0.6, 1.6, n_modes)
    direction = rng.uniform(0.0, np.pi, n_modes)
    kx = 2.0 * np.pi / lam * np.cos(direction)
    m = np.round(perimeter_m / lam * np.sin(direction))
    ku = 2.0 * np.pi * m / perimeter_m
    phase = rng.uniform(0.0, 2.0 * np.pi, n_modes)
    weight = rng.uniform(0.5, 1.0, n_modes)
    weight *= amp_m / weight.sum()
    u = np.arange(n_vertices) * (perimeter_m / n_vertices)
    out = np.zeros((k, n_vertices))
    for i in range(n_modes):  # a handful of modes; each is a full (K, M) numpy evaluation
        out += weight[i] * np.cos(kx[i] * station_m[:, None] + ku[i] * u[None, :] + phase[i])
    return out
