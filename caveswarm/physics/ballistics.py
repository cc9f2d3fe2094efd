"""Closed-form ballistics of a point mass in uniform gravity, without drag: each formula once.

Source: projectile motion in uniform gravity (any mechanics text); SI units throughout
(m, s, m/s, m/s^2). z is up; g > 0 is the magnitude of gravity.

The scalar formulas (`flight_time_s`, `arc_z_m`, `arc_vz_mps`, `aim_vz_mps`) are plain
arithmetic that works on floats and on numpy arrays alike (they broadcast). The compiled
kernels of the planner and of the flight call the same source compiled by numba (the ``*_nb``
names below): one formula, the same IEEE operations in the same order on either path.

On top of them, the numpy closed forms of the minimum-speed hop under a ceiling
(`ballistic_min_dv` and its parts) and the arc samples `arc_points`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

__all__ = [
    "aim_vz_mps",
    "arc_points",
    "arc_vz_mps",
    "arc_z_m",
    "ballistic_min_dv",
    "flight_time_s",
]


# ----------------------------------------------------------------------------- scalar formulas


def flight_time_s(vz, dz, g):
    """Time (s) from launch at vertical speed ``vz`` (m/s) until the arc is ``dz`` (m) above the
    launch on its descending branch: t = (vz + sqrt(vz^2 - 2 g dz)) / g; where the arc never
    gets that high, the apex time vz / g (the root clipped at zero)."""
    return (vz + np.sqrt(np.maximum(vz * vz - 2.0 * g * dz, 0.0))) / g


def arc_z_m(z0, vz, t, g):
    """Height (m) of the arc at time ``t`` (s) after launch from ``z0`` (m) at vertical speed
    ``vz`` (m/s): z(t) = z0 + vz t - g t^2 / 2. (Horizontally the motion is uniform: x0 + vx t.)"""
    return z0 + vz * t - 0.5 * g * (t * t)


def arc_vz_mps(vz, t, g):
    """Vertical speed (m/s) at time ``t`` (s) after launch at ``vz`` (m/s): vz - g t."""
    return vz - g * t


def aim_vz_mps(dz, T, g):
    """Vertical launch speed (m/s) that rises ``dz`` (m) in exactly ``T`` (s), fixed-time
    ballistic targeting (z(T) = z0 + dz solved for vz): dz / T + g T / 2."""
    return dz / T + 0.5 * g * T


# The same formulas compiled, for the kernels (numba calls only compiled functions).
_jit = njit(cache=True, nogil=True, error_model="numpy")
flight_time_s_nb = _jit(flight_time_s)
arc_z_m_nb = _jit(arc_z_m)
arc_vz_mps_nb = _jit(arc_vz_mps)
aim_vz_mps_nb = _jit(aim_vz_mps)


# ----------------------------------------------------------------------------- minimum-speed hop


def free_arc(R, dz, g):
    """Unconstrained minimum-speed arc (vx, vz, apex) for ranges R >= 0 (broadcasts).

    Closed form (tan(theta) = (dz + L) / R, L = hypot(R, dz)): vz^2 = g (dz + L)^2 / (2 L),
    vx^2 = g R^2 / (2 L), apex = (dz + L)^2 / (4 L); all zero for a zero-length hop."""
    L = np.hypot(R, dz)
    pos = L > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        lift = (dz + L) ** 2
        apex = np.where(pos, lift / (4.0 * L), 0.0)
        vz = np.sqrt(np.where(pos, g * lift / (2.0 * L), 0.0))
        vx = np.sqrt(np.where(pos, g * R**2 / (2.0 * L), 0.0))
    return vx, vz, apex


def capped_arc(R, dz, cap, g):
    """Arc (vx, vz, t) whose apex is exactly ``cap`` above the launch (clipped at 0), landing
    on the descending branch: vz = sqrt(2 g h), t = `flight_time_s`, vx = R / t.
    (On the descending branch apex grows with launch angle while speed falls towards the
    optimum, so the cheapest arc under a ceiling lower than the optimum's apex touches it.)"""
    with np.errstate(divide="ignore", invalid="ignore"):
        vz = np.sqrt(2.0 * g * np.maximum(cap, 0.0))
        t = flight_time_s(vz, dz, g)
        vx = np.where(t > 0.0, R / t, 0.0)
    return vx, vz, t


def arc_feasible(R, dz, cap, t):
    """The apex must reach the target height (tolerance for caps computed equal to dz); a zero
    apex over level ground would need infinite speed."""
    return (cap >= np.maximum(dz, 0.0) - 1e-9) & ((t > 0.0) | (R == 0.0))


def min_speed_arc(range_m, dz_m, max_apex_m, g):
    """Min-speed arc components (vx, vz, t, apex, feasible); see `ballistic_min_dv`."""
    R = np.abs(np.asarray(range_m, dtype=float))
    dz = np.asarray(dz_m, dtype=float)
    cap = np.asarray(max_apex_m, dtype=float)
    R, dz, cap = np.broadcast_arrays(R, dz, cap)
    g = float(g)
    vx_free, vz_free, apex_free = free_arc(R, dz, g)
    vx_cap, vz_cap, _ = capped_arc(R, dz, cap, g)
    limited = apex_free > cap
    vx = np.where(limited, vx_cap, vx_free)
    vz = np.where(limited, vz_cap, vz_free)
    apex = np.where(limited, np.maximum(cap, 0.0), apex_free)
    t = flight_time_s(vz, dz, g)
    return vx, vz, t, apex, arc_feasible(R, dz, cap, t)


def ballistic_min_dv(
    range_m: ArrayLike, dz_m: ArrayLike, max_apex_m: ArrayLike, g: float
) -> dict[str, np.ndarray]:
    """Minimum-speed ballistic hop under a ceiling, in closed form (no mesh). Broadcasts.

    Args:
        range_m: horizontal distance launch -> landing (m, >= 0).
        dz_m: landing height minus launch height (m; positive is uphill).
        max_apex_m: highest the arc may rise above the LAUNCH point (m): the local ceiling
            minus robot radius and margin, minus the launch height. ``inf`` for no ceiling.
        g: gravity (m/s^2).

    Returns a dict of arrays (NaN where infeasible, i.e. where ``max_apex_m < max(dz_m, 0)``):
        ``v0`` launch speed (m/s), ``angle_rad`` launch elevation above horizontal,
        ``t_flight_s`` time of flight (s), ``apex_m`` apex above launch (m),
        ``dv_launch`` launch delta-v (m/s; equals v0 for an impulsive launch from rest).

    Source: projectile motion in uniform gravity without drag. Unconstrained minimum speed
    v0^2 = g (dz + sqrt(R^2 + dz^2)) at tan(theta) = (dz + sqrt(R^2 + dz^2)) / R (the classic
    minimum-energy trajectory); when its apex (dz + L)^2 / (4 L) exceeds the cap, the optimum
    is the arc whose apex equals the cap: vz = sqrt(2 g h), t = (vz + sqrt(vz^2 - 2 g dz)) / g,
    vx = R / t. Landing is always on the descending branch.
    """
    vx, vz, t, apex, ok = min_speed_arc(range_m, dz_m, max_apex_m, g)
    v0 = np.hypot(vx, vz)
    nan = np.nan
    return {
        "v0": np.where(ok, v0, nan),
        "angle_rad": np.where(ok, np.arctan2(vz, vx), nan),
        "t_flight_s": np.where(ok, t, nan),
        "apex_m": np.where(ok, apex, nan),
        "dv_launch": np.where(ok, v0, nan),
    }


# ----------------------------------------------------------------------------- arc samples


def arc_points(
    start: np.ndarray,
    v0_vec: np.ndarray,
    t_flight_s: np.ndarray,
    g: float,
    n: int,
    frac: np.ndarray | None = None,
) -> np.ndarray:
    """Centre positions (K, n, 3) along K arcs (m): p(t) = p0 + v0 t - (g t^2 / 2) z_hat.

    At n equal time steps from launch to landing, or at the fractions of the flight time in
    ``frac`` ((n,) or (K, n)).
    """
    s = np.linspace(0.0, 1.0, n) if frac is None else np.asarray(frac, dtype=float)
    t = np.asarray(t_flight_s, dtype=float)[:, None] * s
    p = start[:, None, :] + v0_vec[:, None, :] * t[:, :, None]
    p[:, :, 2] = arc_z_m(start[:, None, 2], v0_vec[:, None, 2], t, g)
    return p
