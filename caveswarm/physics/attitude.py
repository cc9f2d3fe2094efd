"""Attitude of SphereX: rigid body with three reaction wheels and the PD law of eq. 4.

Eq. 4 of the paper: tau_rw = -Kp (e_des - e_act) - Kd (w_des - w_act), with e Euler angles
(rad) and w body rates (rad/s). FACTS.md (checked): as printed it stabilises only when tau_rw
is the torque the motors apply to the WHEELS, so the body feels -tau_rw. ``sign="wheel"`` (the
default) does that; ``sign="body"`` applies tau_rw to the body directly and diverges, as the
test shows.

Dynamics (body frame, wheels at the centre of mass, wheel momentum h (N m s)):
    I dw/dt = -w x (I w + h) - tau_w,      dh/dt = tau_w
Kinematics: 3-2-1 (yaw psi, pitch theta, roll phi) Euler angles, e = (phi, theta, psi):
    phi'   = p + (q sin phi + r cos phi) tan theta
    theta' = q cos phi - r sin phi
    psi'   = (q sin phi + r cos phi) / cos theta
Wheel limits: |tau_w| <= wheel_torque_max per axis; a wheel at its speed limit cannot be
driven further in the same direction. All arrays are (K, 3) for K robots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError


@dataclass(frozen=True)
class AttitudeParams:
    """Inertia and gains (FACTS.md: I = 0.012 kg m^2, Kp = 0.048, Kd = 0.0432 give 2 rad/s
    natural frequency and damping 0.9). Wheel numbers are ASSUMPTIONS (small COTS wheels)."""

    inertia_kg_m2: float = 0.012
    kp_nm_per_rad: float = 0.048
    kd_nms_per_rad: float = 0.0432
    wheel_torque_max_nm: float = 0.02
    wheel_inertia_kg_m2: float = 2.0e-5
    wheel_speed_max_radps: float = 628.0  # 6000 rpm

    def __post_init__(self) -> None:
        for name in (
            "inertia_kg_m2",
            "kp_nm_per_rad",
            "kd_nms_per_rad",
            "wheel_torque_max_nm",
            "wheel_inertia_kg_m2",
            "wheel_speed_max_radps",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f"attitude.{name}", v, "must be a finite number > 0")

    @property
    def wheel_momentum_max_nms(self) -> float:
        """Largest momentum one wheel stores (N m s)."""
        return self.wheel_inertia_kg_m2 * self.wheel_speed_max_radps


def euler_rates(e: np.ndarray, w: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angle rates (K,3) (rad/s) from angles e (K,3) and body rates w (K,3)."""
    phi, theta = e[:, 0], e[:, 1]
    p, q, r = w[:, 0], w[:, 1], w[:, 2]
    s, c = np.sin(phi), np.cos(phi)
    a = q * s + r * c
    return np.column_stack([p + a * np.tan(theta), q * c - r * s, a / np.cos(theta)])


def pd_torque(
    e: np.ndarray, w: np.ndarray, e_des: np.ndarray, w_des: np.ndarray, params: AttitudeParams
) -> np.ndarray:
    """Eq. 4: tau_rw = -Kp (e_des - e) - Kd (w_des - w) (N m), before limits."""
    return -params.kp_nm_per_rad * (e_des - e) - params.kd_nms_per_rad * (w_des - w)


def _limited_wheel_torque(tau: np.ndarray, h: np.ndarray, params: AttitudeParams) -> np.ndarray:
    tau = np.clip(tau, -params.wheel_torque_max_nm, params.wheel_torque_max_nm)
    h_max = params.wheel_momentum_max_nms
    saturated = ((h >= h_max) & (tau > 0.0)) | ((h <= -h_max) & (tau < 0.0))
    return np.where(saturated, 0.0, tau)


def simulate_attitude(
    e_des: ArrayLike,
    e0: ArrayLike = (0.0, 0.0, 0.0),
    w0: ArrayLike = (0.0, 0.0, 0.0),
    w_des: ArrayLike = (0.0, 0.0, 0.0),
    t_end_s: float = 10.0,
    dt_s: float = 0.002,
    params: AttitudeParams | None = None,
    sign: str = "wheel",
) -> dict[str, np.ndarray]:
    """Integrate the closed loop (RK4, fixed step ``dt_s``) for K robots at once.

    ``e_des``, ``e0``, ``w0``, ``w_des``: (3,) or (K,3). ``sign``: "wheel" (tau_rw drives the
    wheels; stable) or "body" (tau_rw applied to the body as eq. 4 reads; unstable).
    Returns ``t_s`` (T,), ``e_rad`` (T,K,3), ``w_radps`` (T,K,3), ``h_nms`` (T,K,3) wheel
    momentum, ``tau_nm`` (T,K,3) commanded wheel torque after limits.
    """
    params = params or AttitudeParams()
    if sign not in ("wheel", "body"):
        raise ConfigError("attitude.sign", sign, "must be 'wheel' or 'body'")
    if not (dt_s > 0.0 and t_end_s > 0.0):
        raise ConfigError("attitude.dt_s", dt_s, "dt_s and t_end_s must be > 0")
    e_des = np.atleast_2d(np.asarray(e_des, dtype=float))
    K = max(len(e_des), len(np.atleast_2d(e0)))
    e_des = np.broadcast_to(e_des, (K, 3))
    w_des = np.broadcast_to(np.atleast_2d(np.asarray(w_des, dtype=float)), (K, 3))
    e = np.broadcast_to(np.atleast_2d(np.asarray(e0, dtype=float)), (K, 3)).copy()
    w = np.broadcast_to(np.atleast_2d(np.asarray(w0, dtype=float)), (K, 3)).copy()
    h = np.zeros((K, 3))
    inertia = params.inertia_kg_m2
    # "wheel": the motors apply tau_rw to the wheels, the body feels -tau_rw (stable).
    # "body": the body feels +tau_rw as eq. 4 reads, so the wheels take -tau_rw.
    wheel_sign = 1.0 if sign == "wheel" else -1.0

    def deriv(e, w, h):
        tau_rw = pd_torque(e, w, e_des, w_des, params)
        tau_w = _limited_wheel_torque(wheel_sign * tau_rw, h, params)
        dw = (-np.cross(w, inertia * w + h) - tau_w) / inertia
        return euler_rates(e, w), dw, tau_w

    n = int(np.ceil(t_end_s / dt_s))
    t = np.arange(n + 1) * dt_s
    E = np.empty((n + 1, K, 3))
    W = np.empty_like(E)
    Hh = np.empty_like(E)
    T = np.empty_like(E)
    E[0], W[0], Hh[0] = e, w, h
    # Wheel momentum advances with the step's first-stage torque (its effect on the body
    # through the gyroscopic term is small; the body rates use the full RK4 step).
    for i in range(n):
        de1, dw1, tau = deriv(e, w, h)
        de2, dw2, _ = deriv(e + 0.5 * dt_s * de1, w + 0.5 * dt_s * dw1, h)
        de3, dw3, _ = deriv(e + 0.5 * dt_s * de2, w + 0.5 * dt_s * dw2, h)
        de4, dw4, _ = deriv(e + dt_s * de3, w + dt_s * dw3, h)
        e = e + dt_s / 6.0 * (de1 + 2 * de2 + 2 * de3 + de4)
        w = w + dt_s / 6.0 * (dw1 + 2 * dw2 + 2 * dw3 + dw4)
        h_max = params.wheel_momentum_max_nms
        h = np.clip(h + dt_s * tau, -h_max, h_max)
        E[i + 1], W[i + 1], Hh[i + 1], T[i] = e, w, h, tau
    T[n] = T[n - 1] if n > 0 else 0.0
    return {"t_s": t, "e_rad": E, "w_radps": W, "h_nms": Hh, "tau_nm": T}


def settling_time_s(t_s: np.ndarray, e_rad: np.ndarray, e_des: ArrayLike, tol_rad: float = 0.005):
    """First time (K,) after which every Euler-angle error stays within ``tol_rad`` (inf if
    never). ``e_rad`` (T,K,3) as returned by `simulate_attitude`."""
    err = np.abs(e_rad - np.broadcast_to(np.asarray(e_des, float), e_rad.shape[1:])).max(axis=2)
    inside = err <= tol_rad
    # Last sample outside the band; settled from the next one on.
    outside_rev = ~inside[::-1]
    last_out = len(t_s) - 1 - np.argmax(outside_rev, axis=0)
    never_out = ~outside_rev.any(axis=0)
    settled_idx = np.where(never_out, 0, last_out + 1)
    return np.where(settled_idx < len(t_s), t_s[np.minimum(settled_idx, len(t_s) - 1)], np.inf)


def slew_time_s(angle_rad: ArrayLike, params: AttitudeParams | None = None) -> np.ndarray:
    """Rest-to-rest slew time (s) through ``angle_rad`` about one axis, time-optimal with the
    wheel limits: bang-bang 2 sqrt(theta I / tau_max) while the peak momentum sqrt(theta I
    tau_max) fits the wheel; otherwise accelerate, coast at h_max, brake:
    theta I / h_max + h_max / tau_max. Source: elementary rigid-body kinematics; ASSUMPTION:
    one wheel does the slew (an eigen-axis slew about a diagonal would be a little faster).
    """
    p = params or AttitudeParams()
    th = np.abs(np.asarray(angle_rad, dtype=float))
    inertia, tau, h_max = p.inertia_kg_m2, p.wheel_torque_max_nm, p.wheel_momentum_max_nms
    bang = 2.0 * np.sqrt(th * inertia / tau)
    coast = th * inertia / h_max + h_max / tau
    return np.where(np.sqrt(th * inertia * tau) <= h_max, bang, coast)


def thrust_slew_time_s(
    v0_vec: ArrayLike, params: AttitudeParams | None = None, axis: ArrayLike = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """Slew time (s, (K,)) to turn the thrust axis (body +z, ``axis`` in the world frame,
    default straight up: ASSUMPTION the robot rests upright) onto each launch velocity
    ``v0_vec`` (K,3). Zero-speed hops need no slew."""
    v = np.atleast_2d(np.asarray(v0_vec, dtype=float))
    speed = np.linalg.norm(v, axis=1)
    ax = np.asarray(axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    cosang = np.where(speed > 0, (v @ ax) / np.where(speed > 0, speed, 1.0), 1.0)
    ang = np.arccos(np.clip(cosang, -1.0, 1.0))
    return np.where(np.isfinite(ang), slew_time_s(ang, params), np.nan)
