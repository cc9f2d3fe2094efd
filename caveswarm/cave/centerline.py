"""Passage centrelines: meandering plan-view paths with bounded curvature, and side branches."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.spatial import cKDTree

# Heading deviation cap: below 90 deg a passage never turns back on itself, so it cannot cross
# itself however it meanders.
MAX_HEADING_RAD = np.deg2rad(75.0)


@dataclass(frozen=True)
class Passage:
    """One passage sampled along its centreline (K samples; arrays in metres).

    `floor` are the floor points under the centreline, `points` the centreline itself at the
    section's widest level, `tangent`/`normal` unit horizontal vectors (normal points left).
    """

    station_m: np.ndarray
    floor: np.ndarray
    points: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    width_m: np.ndarray
    height_m: np.ndarray
    parent: int | None = None
    junction_station_m: float | None = None

    @property
    def length_m(self) -> float:
        return float(self.station_m[-1] - self.station_m[0])


def _raw_meander(s: np.ndarray, wavelength_m: float, rng: np.random.Generator) -> np.ndarray:
    """Zero-mean unit-scale heading wiggle: a few sine modes around the meander wavelength."""
    n_modes = 4
    lam = wavelength_m * rng.uniform(0.5, 1.5, n_modes) / np.arange(1, n_modes + 1) ** 0.5
    amp = 1.0 / np.arange(1, n_modes + 1)
    phase = rng.uniform(0.0, 2.0 * np.pi, n_modes)
    raw = (amp[:, None] * np.sin(2.0 * np.pi * s[None, :] / lam[:, None] + phase[:, None])).sum(0)
    return raw / amp.sum()


def _heading(raw: np.ndarray, scale: float, cap_rad: float) -> np.ndarray:
    return cap_rad * np.tanh(scale * raw / cap_rad)


def _sinuosity(theta: np.ndarray, ds: float) -> float:
    x = np.sum(np.cos(theta)) * ds
    y = np.sum(np.sin(theta)) * ds
    return theta.size * ds / max(np.hypot(x, y), 1e-12)


def meander_heading(
    s: np.ndarray,
    sinuosity: float,
    min_bend_radius_m: float,
    wavelength_m: float,
    rng: np.random.Generator,
    cap_rad: float = MAX_HEADING_RAD,
) -> np.ndarray:
    """Heading deviation theta(s) (rad) with the asked sinuosity and curvature <= 1/min bend radius.

    The amplitude is found by bisection on the realised sinuosity (length over chord); if the
    tightest bend is sharper than allowed, the wavelengths are stretched, which lowers curvature
    at the same amplitude, and the bisection runs again.
    """
    if sinuosity <= 1.0 + 1e-9 or s.size < 3:
        return np.zeros_like(s)
    ds = float(s[1] - s[0])
    stretch = 1.0
    base = rng.integers(0, 2**63)
    theta = np.zeros_like(s)
    for _ in range(8):
        raw = _raw_meander(s, wavelength_m * stretch, np.random.default_rng(base))
        lo, hi = 0.0, 20.0
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if _sinuosity(_heading(raw, mid, cap_rad), ds) < sinuosity:
                lo = mid
            else:
                hi = mid
        theta = _heading(raw, lo, cap_rad)
        kappa = np.abs(np.gradient(theta, ds)).max()
        if kappa * min_bend_radius_m <= 1.0:
            return theta
        stretch *= 1.05 * kappa * min_bend_radius_m
    # Could not meet both: keep the curvature bound, give up some sinuosity.
    kappa = np.abs(np.gradient(theta, ds)).max()
    return theta / max(kappa * min_bend_radius_m, 1.0)


def trace(
    s: np.ndarray,
    heading_rad: np.ndarray,
    origin_xy: np.ndarray,
    s_origin: float,
    floor_z0: float,
    grade: float,
    width_m: float,
    height_m: float,
    centre_height_m: float,
    parent: int | None = None,
    junction_station_m: float | None = None,
) -> Passage:
    """Integrate a heading into a passage whose station `s_origin` lies at `origin_xy`."""
    x = cumulative_trapezoid(np.cos(heading_rad), s, initial=0.0)
    y = cumulative_trapezoid(np.sin(heading_rad), s, initial=0.0)
    i0 = int(np.argmin(np.abs(s - s_origin)))
    x += origin_xy[0] - x[i0]
    y += origin_xy[1] - y[i0]
    z = floor_z0 + grade * (s - s_origin)
    floor = np.stack([x, y, z], axis=-1)
    tangent = np.stack([np.cos(heading_rad), np.sin(heading_rad), np.zeros_like(s)], axis=-1)
    normal = np.stack([-np.sin(heading_rad), np.cos(heading_rad), np.zeros_like(s)], axis=-1)
    points = floor + np.array([0.0, 0.0, centre_height_m])
    return Passage(
        s,
        floor,
        points,
        tangent,
        normal,
        np.full(s.shape, width_m),
        np.full(s.shape, height_m),
        parent,
        junction_station_m,
    )


def clear_prefix(
    candidate_xy: np.ndarray,
    skip: int,
    others: list[tuple[cKDTree, float]],
    half_width_m: float,
    margin_m: float,
) -> int:
    """How many leading samples of a new passage keep clear of the passages already laid out.

    The first `skip` samples (inside the junction) are exempt; after them every sample must be
    farther from each other passage's centreline than the two half widths plus a margin.
    Returns the length of the clean prefix.
    """
    n = candidate_xy.shape[0]
    bad = np.zeros(n, dtype=bool)
    for tree, other_half in others:
        d, _ = tree.query(candidate_xy)
        bad |= d < half_width_m + other_half + margin_m
    bad[:skip] = False
    hits = np.flatnonzero(bad)
    return n if hits.size == 0 else int(hits[0])
