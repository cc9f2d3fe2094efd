"""Flying planned hops: seeded launch errors, an optional mid-course correction, the landing.

`execute_hops` flies the rows of a `HopPlan` (physics.hop_plan) with errors drawn from the
generator passed in; the flights themselves are one compiled pass (`_fly`) over the closed
forms of `physics.ballistics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.ballistics import aim_vz_mps_nb, arc_vz_mps_nb, arc_z_m_nb, flight_time_s_nb
from caveswarm.physics.body import SphereX
from caveswarm.physics.hop_plan import HopConfig, HopPlan, _brake, _fuel
from caveswarm.physics.rocket import propellant_for_delta_v_kg

__all__ = ["HopNoise", "HopOutcome", "execute_hops"]


@dataclass(frozen=True)
class HopNoise:
    """Launch execution error (1 sigma). ASSUMPTION: values are illustrative, not the paper's.

    - ``speed_frac``: relative error of the launch speed.
    - ``pointing_rad``: pointing error of the thrust axis, per perpendicular axis.
    - ``mcc_frac`` / ``mcc_floor_mps``: error of a mid-course correction burn (relative to its
      size, plus an absolute floor from the navigation estimate).
    """

    speed_frac: float = 0.02
    pointing_rad: float = 0.02
    mcc_frac: float = 0.05
    mcc_floor_mps: float = 0.01


@dataclass
class HopOutcome:
    """Flown hops (K,). Landing is on the horizontal plane of the target height (m)."""

    landing: np.ndarray  # (K,3)
    miss_m: np.ndarray  # horizontal distance landing -> target
    t_flight_s: np.ndarray
    landing_speed_mps: np.ndarray
    dv_launch_mps: np.ndarray
    dv_mcc_mps: np.ndarray
    dv_brake_mps: np.ndarray
    dv_total_mps: np.ndarray
    propellant_kg: np.ndarray
    hard_landing: np.ndarray
    # (K,3) m/s just before touchdown, before any braking burn (landing modes that roll on,
    # `physics.mobility`, start from it).
    landing_velocity: np.ndarray | None = None


_DEFAULT_NOISE = HopNoise()  # frozen: one instance serves every call without noise given
_SQRT3 = float(np.sqrt(3.0))  # the correction's error splits evenly over three axes


@njit(cache=True, nogil=True, error_model="numpy")
def _fly(start, target, v0, t_plan, launch_noise, mcc_noise, g, speed_frac, pointing_rad,
         mcc_frac, mcc_floor, mid_course, mcc_at_frac):  # fmt: skip
    """The flights of `execute_hops` (K hops), hop by hop in one compiled pass: landing
    (K, 3) (m), velocity at landing and actual launch velocity (K, 3) (m/s), correction
    delta-v (K,) (m/s) and flight time (K,) (s).

    The launch velocity is the planned one perturbed (`_perturb_one`, normals
    ``launch_noise`` (K, 3)). Ballistic flight in uniform gravity (`physics.ballistics`),
    landing on the plane of the target height on the descending branch. With
    ``mid_course``, at ``mcc_at_frac`` of the planned time T_p a burn re-aims at the target for
    the planned arrival (fixed-time ballistic targeting: v = (p_T - p_c + (g/2) T^2 z_hat) / T,
    T = T_p - t_c), with an error of 1 sigma = mcc_frac |dv| + mcc_floor split evenly over the
    three axes (normals ``mcc_noise`` (K, 3))."""
    K = start.shape[0]
    land = np.empty((K, 3))
    v_end = np.empty((K, 3))
    v_act = np.empty((K, 3))
    dv_mcc = np.zeros(K)
    t_total = np.empty(K)
    p = np.empty(3)
    v = np.empty(3)
    for i in range(K):
        _perturb_one(v0[i], launch_noise[i], speed_frac, pointing_rad, v_act[i])
        t0 = 0.0
        p[:] = start[i]
        v[:] = v_act[i]
        if mid_course:
            # Where the correction burns, and the velocity that arrives at the planned time.
            t0 = mcc_at_frac * t_plan[i]
            p[0] = start[i, 0] + v_act[i, 0] * t0
            p[1] = start[i, 1] + v_act[i, 1] * t0
            p[2] = arc_z_m_nb(start[i, 2], v_act[i, 2], t0, g)
            T = np.maximum(t_plan[i] - t0, 1e-9)
            v[0] = (target[i, 0] - p[0]) / T
            v[1] = (target[i, 1] - p[1]) / T
            v[2] = aim_vz_mps_nb(target[i, 2] - p[2], T, g)
            d0 = v[0] - v_act[i, 0]
            d1 = v[1] - v_act[i, 1]
            d2 = v[2] - arc_vz_mps_nb(v_act[i, 2], t0, g)
            dv_mcc[i] = np.sqrt((d0 * d0 + d1 * d1) + d2 * d2)
            sig = mcc_frac * dv_mcc[i] + mcc_floor
            for k in range(3):
                v[k] += mcc_noise[i, k] * (sig / _SQRT3)
        t = flight_time_s_nb(v[2], target[i, 2] - p[2], g)
        land[i, 0] = p[0] + v[0] * t
        land[i, 1] = p[1] + v[1] * t
        land[i, 2] = arc_z_m_nb(p[2], v[2], t, g)
        v_end[i, 0] = v[0]
        v_end[i, 1] = v[1]
        v_end[i, 2] = arc_vz_mps_nb(v[2], t, g)
        t_total[i] = t0 + t if mid_course else t
    return land, v_end, v_act, dv_mcc, t_total


@njit(cache=True, nogil=True)
def _perturb_one(v, n, frac, angle, out):
    """Velocity v (3,) with a relative magnitude error (1 sigma ``frac``, normal n[0]) and a
    pointing error perpendicular to it (1 sigma ``angle`` rad per axis, normals n[1], n[2],
    about any basis: the error is isotropic about v), into out (3,)."""
    speed = np.sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])
    if speed > 0:
        vx, vy, vz = v[0] / speed, v[1] / speed, v[2] / speed
    else:
        vx, vy, vz = 0.0, 0.0, 1.0
    hx, hy, hz = (0.0, 0.0, 1.0) if abs(vz) < 0.9 else (1.0, 0.0, 0.0)
    e1x, e1y, e1z = vy * hz - vz * hy, vz * hx - vx * hz, vx * hy - vy * hx
    norm = np.sqrt((e1x * e1x + e1y * e1y) + e1z * e1z)
    e1x, e1y, e1z = e1x / norm, e1y / norm, e1z / norm
    e2x, e2y, e2z = vy * e1z - vz * e1y, vz * e1x - vx * e1z, vx * e1y - vy * e1x
    mag = speed * (1.0 + frac * n[0])
    perp = speed * angle
    out[0] = vx * mag + (e1x * n[1] + e2x * n[2]) * perp
    out[1] = vy * mag + (e1y * n[1] + e2y * n[2]) * perp
    out[2] = vz * mag + (e1z * n[1] + e2z * n[2]) * perp


def execute_hops(
    plan: HopPlan,
    rng: np.random.Generator,
    g: float,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    noise: HopNoise | None = None,
    mid_course: bool = False,
    mcc_at_frac: float = 0.5,
    config: HopConfig | None = None,
) -> HopOutcome:
    """Fly the feasible hops of ``plan`` with seeded launch errors (infeasible rows give NaN).

    The launch velocity is perturbed by `HopNoise`; without correction the robot lands where
    the perturbed parabola crosses the target height. With ``mid_course`` a burn at
    ``mcc_at_frac`` of the planned flight time re-aims at the target for the planned arrival
    time (fixed-time ballistic targeting: v = (p_T - p_c + g T^2/2 z_hat) / T), itself with
    error. Braking (propulsive landing) cancels the actual landing speed. Propellant by the
    rocket equation over launch + correction + braking. Random numbers come only from ``rng``
    (3 + 3 normals per hop, drawn for every row so the stream does not depend on feasibility).
    """
    robot = robot or SphereX()
    cfg = config or HopConfig()
    noise = noise or _DEFAULT_NOISE
    if not 0.0 < mcc_at_frac < 1.0:
        raise ConfigError("mcc_at_frac", mcc_at_frac, "must be between 0 and 1 (exclusive)")
    K = len(plan.start)
    fuel = _fuel(fuel_kg, K, robot)
    ok = plan.feasible
    # Flown hops are usually all feasible: then no row needs zeroing here or NaN-ing below.
    all_ok = bool(ok.all())
    if all_ok:
        v0p, tp = plan.v0_vec, plan.t_flight_s
    else:
        v0p = np.where(ok[:, None], plan.v0_vec, 0.0)
        tp = np.where(ok, plan.t_flight_s, 0.0)
    # Launch, then correction normals: drawn always, the same stream with or without MCC.
    launch_noise, mcc_noise = rng.standard_normal((2, K, 3))
    land, v_end, v_act, dv_mcc, t_total = _fly(
        plan.start, plan.target, v0p, tp, launch_noise, mcc_noise, float(g), noise.speed_frac,
        noise.pointing_rad, noise.mcc_frac, noise.mcc_floor_mps, mid_course, mcc_at_frac,
    )  # fmt: skip
    v_land = np.linalg.norm(v_end, axis=1)
    dv_brake, impact = _brake(v_land, cfg)
    dv_launch = np.linalg.norm(v_act, axis=1)
    dv_total = dv_launch + dv_mcc + dv_brake
    prop = propellant_for_delta_v_kg(robot.isp_s, robot.dry_mass_kg + fuel, dv_total)
    miss = land - plan.target
    rows = [np.hypot(miss[:, 0], miss[:, 1]), t_total, v_land, dv_launch, dv_mcc, dv_brake,
            dv_total, prop]  # fmt: skip
    hard = impact > cfg.max_safe_impact_mps
    if not all_ok:
        # NaN out the infeasible rows of every field in one call (one row per field).
        rows = np.where(ok, np.array(rows), np.nan)
        land = np.where(ok[:, None], land, np.nan)
        v_end = np.where(ok[:, None], v_end, np.nan)
        hard &= ok
    return HopOutcome(land, *rows, hard_landing=hard, landing_velocity=v_end)
