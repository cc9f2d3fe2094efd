"""Ballistic hops of SphereX robots: analytic planning, mesh-checked planning, execution, skylight.

Model (see docs/model/physics.md for every assumption):
- The robot is a point mass carrying a sphere of radius r; positions are sphere centres (m).
- Launch and braking burns are impulsive (burn times of a few tenths of a second against flight
  times of seconds); gravity losses during the burns are neglected. No atmosphere (Mars' thin
  air is neglected; Earth drag too: an ASSUMPTION stated in the docs).
- Propellant by the rocket equation on the summed delta-v of one hop (launch + mid-course +
  braking), which equals burning them one after another.

Everything is vectorised over K hops (structure of arrays); the only Python loop runs over
candidate stages (at most ``HopConfig.n_candidates + 3``), never over robots.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import IntEnum
from functools import lru_cache
from typing import Protocol

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.body import SphereX, gravity_mps2
from caveswarm.physics.rocket import propellant_for_delta_v_kg

__all__ = [
    "CaveLike",
    "HopConfig",
    "HopNoise",
    "HopOutcome",
    "HopPlan",
    "Infeasible",
    "arc_points",
    "ballistic_min_dv",
    "execute_hops",
    "plan_hops",
    "plan_hops_analytic",
    "rest_position",
    "skylight_ascent",
    "skylight_descent",
]


class Infeasible(IntEnum):
    """Why a hop was refused (``HopPlan.reason``); OK means feasible."""

    OK = 0
    CEILING_TOO_LOW = 1  # no arc under the ceiling reaches the target (or within the speed cap)
    BLOCKED = 2  # walls, boulders or the floor cut every candidate arc
    NOT_ENOUGH_PROPELLANT = 3  # geometrically fine, but the fuel on board does not cover it
    TARGET_NOT_ON_FLOOR = 4  # not a resting position: off the floor, or overlapping a boulder
    SPEED_LIMIT = 5  # even without a ceiling the launch speed would exceed max_launch_speed_mps


# Plain-int reason codes for array work (IntEnum operands are slow to convert in numpy).
_OK = int(Infeasible.OK)
_CEILING = int(Infeasible.CEILING_TOO_LOW)
_BLOCKED = int(Infeasible.BLOCKED)
_FUEL = int(Infeasible.NOT_ENOUGH_PROPELLANT)
_OFF_FLOOR = int(Infeasible.TARGET_NOT_ON_FLOOR)
_SPEED = int(Infeasible.SPEED_LIMIT)


class CaveLike(Protocol):
    """The part of `caveswarm.cave.Cave` the planner uses (docs/cave_api.md)."""

    def floor_z(self, xy: np.ndarray) -> np.ndarray: ...
    def ceiling_z(self, xy: np.ndarray) -> np.ndarray: ...
    def clearance(self, points: np.ndarray, upto: np.ndarray | None = None) -> np.ndarray: ...
    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class HopConfig:
    """Planner settings. Lengths in m, speeds in m/s.

    - ``margin_m``: clearance kept beyond the robot radius in flight.
    - ``contact_zone_m``: within this distance of the launch and landing points the required
      clearance ramps linearly from ``r - contact_tol_m`` (touching the floor) to ``r + margin``:
      a robot resting on the floor has clearance r, not r + margin.
    - ``ceiling_allowance_m``: subtracted from the ceiling heights over the plan line: a
      faceted arched roof comes a few cm closer to the apex than the height straight above.
    - ``landing``: "propulsive" (braking burn to ``touchdown_speed_mps``) or "passive" (no
      burn; impact faster than ``max_safe_impact_mps`` is a hard landing).
    - ``n_samples``: arc samples; the chords between them are checked with occlusion rays.
    - ``n_clearance``: interior samples also checked with exact ``cave.clearance`` (the
      slowest query of the cave: raise it for stricter checks, at a cost in speed).
    - ``n_line_samples``: ceiling heights sampled over the straight plan line.
    - ``n_candidates``: apex caps tried per hop at or below the optimum (cheapest first);
      three steeper arcs up to the ceiling are always added for floor obstacles.
    """

    margin_m: float = 0.10
    contact_zone_m: float = 1.0
    contact_tol_m: float = 0.03
    floor_tol_m: float = 0.05
    ceiling_allowance_m: float = 0.03
    landing: str = "propulsive"
    touchdown_speed_mps: float = 0.0
    max_safe_impact_mps: float = 2.0
    max_launch_speed_mps: float = float("inf")
    n_samples: int = 16
    n_clearance: int = 1
    n_line_samples: int = 6
    n_candidates: int = 10

    def __post_init__(self) -> None:
        if self.landing not in ("propulsive", "passive"):
            raise ConfigError("hop.landing", self.landing, "must be 'propulsive' or 'passive'")
        for name in (
            "margin_m",
            "contact_tol_m",
            "floor_tol_m",
            "ceiling_allowance_m",
            "touchdown_speed_mps",
        ):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"hop.{name}", getattr(self, name), "must be >= 0")
        for name in ("contact_zone_m", "max_safe_impact_mps", "max_launch_speed_mps"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"hop.{name}", getattr(self, name), "must be > 0")
        if self.n_samples < 4:
            raise ConfigError("hop.n_samples", self.n_samples, "must be >= 4")
        if self.n_line_samples < 2:
            raise ConfigError("hop.n_line_samples", self.n_line_samples, "must be >= 2")
        if self.n_clearance < 0:
            raise ConfigError("hop.n_clearance", self.n_clearance, "must be >= 0")
        if self.n_candidates < 6:
            raise ConfigError("hop.n_candidates", self.n_candidates, "must be >= 6")
        if self.landing == "propulsive" and self.touchdown_speed_mps > self.max_safe_impact_mps:
            raise ConfigError(
                "hop.touchdown_speed_mps",
                self.touchdown_speed_mps,
                f"must be <= max_safe_impact_mps = {self.max_safe_impact_mps}",
            )


# ----------------------------------------------------------------------------- analytic core


def _flight_time(vz, dz, g):
    """Time (s) to land dz above the launch on the descending branch: (vz + sqrt(vz^2 -
    2 g dz)) / g (apex time where the arc never gets that high)."""
    return (vz + np.sqrt(np.maximum(vz**2 - 2.0 * g * dz, 0.0))) / g


def _free_arc(R, dz, g):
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


def _capped_arc(R, dz, cap, g):
    """Arc (vx, vz, t) whose apex is exactly ``cap`` above the launch (clipped at 0), landing
    on the descending branch: vz = sqrt(2 g h), t = (vz + sqrt(vz^2 - 2 g dz)) / g, vx = R / t.
    (On the descending branch apex grows with launch angle while speed falls towards the
    optimum, so the cheapest arc under a ceiling lower than the optimum's apex touches it.)"""
    with np.errstate(divide="ignore", invalid="ignore"):
        vz = np.sqrt(2.0 * g * np.maximum(cap, 0.0))
        t = (vz + np.sqrt(np.maximum(vz**2 - 2.0 * g * dz, 0.0))) / g
        vx = np.where(t > 0.0, R / t, 0.0)
    return vx, vz, t


def _arc_feasible(R, dz, cap, t):
    """The apex must reach the target height (tolerance for caps computed equal to dz); a zero
    apex over level ground would need infinite speed."""
    return (cap >= np.maximum(dz, 0.0) - 1e-9) & ((t > 0.0) | (R == 0.0))


def _ballistic(range_m, dz_m, max_apex_m, g):
    """Min-speed arc components (vx, vz, t, apex, feasible); see `ballistic_min_dv`."""
    R = np.abs(np.asarray(range_m, dtype=float))
    dz = np.asarray(dz_m, dtype=float)
    cap = np.asarray(max_apex_m, dtype=float)
    R, dz, cap = np.broadcast_arrays(R, dz, cap)
    g = float(g)
    vx_free, vz_free, apex_free = _free_arc(R, dz, g)
    vx_cap, vz_cap, _ = _capped_arc(R, dz, cap, g)
    limited = apex_free > cap
    vx = np.where(limited, vx_cap, vx_free)
    vz = np.where(limited, vz_cap, vz_free)
    apex = np.where(limited, np.maximum(cap, 0.0), apex_free)
    # From the chosen vz (a 0-d array for scalar inputs: numpy squares those exactly, while
    # a numpy scalar's ** 2 goes through pow), as the plans have always been computed.
    t = _flight_time(vz, dz, g)
    return vx, vz, t, apex, _arc_feasible(R, dz, cap, t)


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
    vx, vz, t, apex, ok = _ballistic(range_m, dz_m, max_apex_m, g)
    v0 = np.hypot(vx, vz)
    nan = np.nan
    return {
        "v0": np.where(ok, v0, nan),
        "angle_rad": np.where(ok, np.arctan2(vz, vx), nan),
        "t_flight_s": np.where(ok, t, nan),
        "apex_m": np.where(ok, apex, nan),
        "dv_launch": np.where(ok, v0, nan),
    }


# ----------------------------------------------------------------------------- plans


@dataclass
class HopPlan:
    """K planned hops (structure of arrays). Infeasible rows keep NaN kinematics and a reason.

    Units: positions m (K,3), speeds m/s, times s, propellant kg. ``apex_m`` is above launch.
    """

    start: np.ndarray
    target: np.ndarray
    v0_vec: np.ndarray  # (K,3) launch velocity
    v0_mps: np.ndarray
    angle_rad: np.ndarray
    t_flight_s: np.ndarray
    apex_m: np.ndarray
    landing_speed_mps: np.ndarray
    dv_launch_mps: np.ndarray
    dv_brake_mps: np.ndarray
    dv_total_mps: np.ndarray
    propellant_kg: np.ndarray
    hard_landing: np.ndarray  # bool (K,): impact above max_safe_impact_mps
    reason: np.ndarray  # int8 (K,), values of Infeasible

    @property
    def feasible(self) -> np.ndarray:
        """Bool (K,): the hop can be flown."""
        return self.reason == _OK

    def reason_names(self) -> list[str]:
        """Reason of each row as a name, for tables and logs."""
        return [Infeasible(int(r)).name for r in self.reason]

    def packed(self) -> np.ndarray:
        """(K, 20) float64: the fields side by side, a row per hop (booleans and reasons are
        exact in float64); `HopPlan.unpacked` turns rows back into a plan."""
        rows = np.empty((len(self.start), 20))
        for name, col, _ in _PACKED:  # (column_stack would first make every field 2-D)
            rows[:, col] = getattr(self, name)
        return rows

    @staticmethod
    def unpacked(rows: np.ndarray) -> HopPlan:
        """The plan of packed rows (K, 20): float fields are views of ``rows``."""
        return HopPlan(*(rows[:, col] if dtype is None else rows[:, col].astype(dtype)
                         for _, col, dtype in _PACKED))


# `HopPlan.packed` columns: (field, column or columns, dtype to restore; None: float64).
_PACKED = (
    ("start", slice(0, 3), None), ("target", slice(3, 6), None), ("v0_vec", slice(6, 9), None),
    *((name, 9 + k, None) for k, name in enumerate((
        "v0_mps", "angle_rad", "t_flight_s", "apex_m", "landing_speed_mps", "dv_launch_mps",
        "dv_brake_mps", "dv_total_mps", "propellant_kg"))),
    ("hard_landing", 18, bool), ("reason", 19, np.int8),
)  # fmt: skip


def _as_points(a: ArrayLike, name: str) -> np.ndarray:
    p = np.asarray(a, dtype=float)
    if p.ndim < 2:
        p = np.atleast_2d(p)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ConfigError(name, p.shape, "must be an array of shape (K, 3)")
    return p


def _brake(v_land: np.ndarray, cfg: HopConfig) -> tuple[np.ndarray, np.ndarray]:
    """Braking delta-v and impact speed (m/s) for the landing mode: a propulsive landing
    burns down to the touchdown speed; a passive one hits at the full landing speed."""
    if cfg.landing == "propulsive":
        return np.maximum(v_land - cfg.touchdown_speed_mps, 0.0), np.minimum(
            v_land, cfg.touchdown_speed_mps
        )
    return np.zeros_like(v_land), v_land


def _landing_costs(vx, vz, t, g, fuel_kg, robot: SphereX, cfg: HopConfig):
    """Launch speed, landing speed, braking dv, total dv, propellant, hard-landing flag
    (rocket equation)."""
    vz_land = vz - g * t
    v_land = np.hypot(vx, vz_land)
    v0 = np.hypot(vx, vz)
    dv_brake, impact = _brake(v_land, cfg)
    dv_total = v0 + dv_brake
    m0 = robot.dry_mass_kg + np.asarray(fuel_kg, dtype=float)
    prop = propellant_for_delta_v_kg(robot.isp_s, m0, dv_total)
    hard = impact > cfg.max_safe_impact_mps
    return v0, v_land, dv_brake, dv_total, prop, hard


def _fill_plan(start, target, u, vx, vz, t, apex, reason, g, fuel_kg, robot, cfg) -> HopPlan:
    v0, v_land, dv_brake, dv_total, prop, hard = _landing_costs(
        vx, vz, t, g, fuel_kg, robot, cfg
    )
    v0_vec = u * vx[:, None]
    v0_vec[:, 2] = vz
    reason = reason.copy()
    geo_ok = reason == _OK
    over = geo_ok & (prop > np.asarray(fuel_kg, dtype=float) + 1e-12)
    reason[over] = _FUEL
    bad = ~geo_ok  # keep costs of propellant-limited hops: the world may want to show them
    v0_vec[bad] = np.nan
    # NaN out the refused hops of every field in one call (one row per field).
    rows = np.array([v0, np.arctan2(vz, vx), t, apex, v_land, v0, dv_brake, dv_total, prop])
    rows = np.where(bad, np.nan, rows)
    return HopPlan(
        start=start,
        target=target,
        v0_vec=v0_vec,
        v0_mps=rows[0],
        angle_rad=rows[1],
        t_flight_s=rows[2],
        apex_m=rows[3],
        landing_speed_mps=rows[4],
        dv_launch_mps=rows[5],
        dv_brake_mps=rows[6],
        dv_total_mps=rows[7],
        propellant_kg=rows[8],
        hard_landing=hard & geo_ok,
        reason=reason,
    )


_FLAT_DIR = np.array([1.0, 0.0])
# Hops per batch of the mesh check: about 0.1 MB of temporaries each, so a team's travels
# (tens of thousands of legs) stay within a few hundred MB.
_PLAN_BLOCK = 2048


def _geometry(start, target):
    """Offset d (K,3), horizontal range R (K,) and horizontal unit direction u (K,3)."""
    d = target - start
    R = np.hypot(d[:, 0], d[:, 1])
    u = np.zeros(d.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Vertical hop: any horizontal direction, the velocity has no x-y part.
        u[:, :2] = np.where((R > 0.0)[:, None], d[:, :2] / R[:, None], _FLAT_DIR)
    return d, R, u


def _fuel(fuel_kg, K, robot: SphereX) -> np.ndarray:
    if fuel_kg is None:
        return np.full(K, robot.propellant_kg)
    f = np.array(fuel_kg, dtype=float)  # a copy: never the caller's array
    if f.shape != (K,):
        f = np.broadcast_to(f, (K,)).copy()
    # NaN propagates through the extremes, so this also refuses NaN.
    if K and not (np.minimum.reduce(f) >= 0.0 and np.maximum.reduce(f) < np.inf):
        bad = ~((f >= 0.0) & (f < np.inf))  # negative, infinite or NaN
        raise ConfigError("fuel_kg", f[bad][:3].tolist(), "must be >= 0")
    return f


def plan_hops_analytic(
    start: ArrayLike,
    target: ArrayLike,
    g: float,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    ceiling_z: ArrayLike = np.inf,
    config: HopConfig | None = None,
) -> HopPlan:
    """Plan K hops without a mesh: flat ceiling at ``ceiling_z`` (m, scalar or (K,)).

    The apex cap is ``ceiling_z - r - margin - z_launch``; everything else (costs, landing,
    propellant check, speed limit) is as in `plan_hops`. Use for quick estimates, the mapping
    layer's hop times and benchmarks; the world should use `plan_hops` with the cave.
    """
    robot = robot or SphereX()
    cfg = config or HopConfig()
    start = _as_points(start, "start")
    target = _as_points(target, "target")
    K = len(start)
    fuel = _fuel(fuel_kg, K, robot)
    d, R, u = _geometry(start, target)
    cap = np.asarray(ceiling_z, dtype=float) - robot.radius_m - cfg.margin_m - start[:, 2]
    vx, vz, t, apex, ok = _ballistic(R, d[:, 2], np.broadcast_to(cap, (K,)), g)
    reason = np.where(ok, _OK, _CEILING).astype(np.int8)
    v0 = np.hypot(vx, vz)
    fast = ok & (v0 > cfg.max_launch_speed_mps)
    if fast.any():
        vxf, vzf, _ = _free_arc(R, d[:, 2], float(g))
        free_fast = np.hypot(vxf, vzf) > cfg.max_launch_speed_mps
        reason[fast] = np.where(free_fast[fast], _SPEED, _CEILING)
    return _fill_plan(start, target, u, vx, vz, t, apex, reason, g, fuel, robot, cfg)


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
    return _arc_at(start, v0_vec, t_flight_s, np.broadcast_to(s, (len(t_flight_s), s.shape[-1])), g)


def _arc_at(start, v0_vec, t_flight_s, frac, g):
    """`arc_points` at fractions ``frac`` (K, n) of the flight times, unchecked."""
    t = t_flight_s[:, None] * frac
    p = start[:, None, :] + v0_vec[:, None, :] * t[:, :, None]
    p[:, :, 2] -= 0.5 * g * t**2
    return p


def _end_ray_dirs() -> np.ndarray:
    az = np.arange(16) * (np.pi / 8.0)
    rings = [
        np.column_stack([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.full(16, np.sin(el))])
        for el in np.deg2rad([-60.0, -40.0, -20.0, 0.0, 40.0])
    ]
    return np.vstack([[[0.0, 0.0, -1.0]], *rings])


_END_RAYS = _end_ray_dirs()
# Ring of 8 chords around each centre chord, at angles k pi/4 from the left side vector
# towards up; the roof-side and floor-side members classify a failure (ceiling or obstacle).
_RING_ANG = np.arange(8) * (np.pi / 4.0)
_RING_COS_SIN = np.array([np.cos(_RING_ANG), np.sin(_RING_ANG)])  # (2, 8)
_RING_UP = (np.sin(_RING_ANG) > 0.3)[None, :]
_RING_DOWN = (np.sin(_RING_ANG) < -0.3)[None, :]
# Left of a horizontal unit vector u: (-u_y, u_x, u_z = 0).
_LEFT_PERM = np.array([1, 0, 2])
_LEFT_SIGN = np.array([-1.0, 1.0, 1.0])
_PLUS_MINUS = np.array([1.0, -1.0])[None, :, None]
_NEAR_DROP_M = np.array([0.0, 0.05, 0.15])[None, :]
_STEEP_FRAC = np.array([1 / 3, 2 / 3, 1.0])[None, :]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)  # shared by every call: must never be written
    return a


@lru_cache(maxsize=16)
def _unit_grid(n: int) -> np.ndarray:
    """n equal steps over [0, 1] (read-only)."""
    return _frozen(np.linspace(0.0, 1.0, n))


@lru_cache(maxsize=16)
def _ladder_frac(n_candidates: int) -> np.ndarray:
    """Ladder of apex caps between h_lo (0) and h_hi (1) (read-only)."""
    # Denser near low arcs, which tight tubes need.
    return _frozen(np.linspace(1.0, 0.0, n_candidates - 3)[1:] ** 1.5)


@lru_cache(maxsize=16)
def _clearance_index(n_samples: int, n_clearance: int) -> np.ndarray:
    """Interior arc samples checked with exact clearance: evenly spread (read-only)."""
    m = min(n_clearance, n_samples - 2)
    return _frozen(np.round(np.linspace(0, n_samples - 1, m + 2)[1:-1]).astype(int))


def _norm3(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis; the arithmetic of np.linalg.norm(x, axis=-1)
    without its per-call overhead."""
    return np.sqrt(np.add.reduce(x * x, axis=-1))


def _any(x: np.ndarray, axis: int) -> np.ndarray:
    """``x.any(axis)`` without the method's Python-level dispatch."""
    return np.logical_or.reduce(x, axis=axis)


def _all(x: np.ndarray, axis: int) -> np.ndarray:
    """``x.all(axis)`` without the method's Python-level dispatch."""
    return np.logical_and.reduce(x, axis=axis)


def _group_starts(hop: np.ndarray) -> np.ndarray:
    """Bool (K,): which rows open a group of ``hop`` (ids in order, each group contiguous)."""
    first = np.empty(len(hop), dtype=bool)
    first[:1] = True
    np.not_equal(hop[1:], hop[:-1], out=first[1:])
    return first


def _check_arcs(
    cave: CaveLike, start, target, u, left, vx, vz, t, g, r, cfg, check_end=False, hop=None
):
    """Check arcs against the mesh. Returns (ok, ceiling_fail, end_bad), bool arrays (K,);
    ``u`` (K,3) is the horizontal unit vector along each hop, ``left`` the one left of it;
    ``ceiling_fail`` marks failed arcs whose first failure is on rock above the robot;
    ``end_bad`` (only with ``check_end``) marks arcs to targets where a resting robot would
    overlap rock (within r - contact_tol of it), e.g. beside a boulder.

    ``hop`` (K,) groups several candidate arcs of one hop (ids 0..H-1 in order, each group
    contiguous and cheapest first; default: every arc its own hop). Arcs after the first that passes
    in their group are left undecided (ok and ceiling_fail False): they cannot be chosen.

    The swept robot ball is checked with occlusion rays on the chords between samples: the
    centre chord and a ring of 8 chords offset perpendicular to it by the required clearance,
    which certifies that free ball to within the ring's gaps (~1 cm on a boulder); and
    with exact ``cave.clearance`` at ``n_clearance`` interior samples (only of arcs whose
    chords are all free: the others fail anyway). One ``occluded`` call takes the chords and
    the end rays together.
    """
    K = len(start)
    n = cfg.n_samples
    hop = np.arange(K) if hop is None else hop
    # The end rays depend on the target only: cast them once per hop, from its first arc.
    # A resting robot at the target must not overlap rock (a boulder or wall beside it): rays
    # of length r - contact_tol from the target centre: straight down and 16 azimuths at
    # -60, -40, -20, 0 and +40 deg (they stay clear of a flat floor r below; the steep ones
    # catch a robot perched on the flank of a boulder).
    ends = target[_group_starts(hop)] if check_end else target[:0]
    # Segments: centre chords (K, n-1), ring chords (8, K, n-1), end rays (hops, 81).
    n_chord = K * (n - 1) * 9
    pts, need, seg_a, seg_b = _arc_rays(
        start, target, u, left, vx, vz, t, float(g), float(r), cfg.contact_zone_m,
        cfg.contact_tol_m, cfg.margin_m, _unit_grid(n - 2), _RING_COS_SIN, ends,
        (r - cfg.contact_tol_m) * _END_RAYS,
    )  # fmt: skip
    blocked = np.asarray(cave.occluded(seg_a, seg_b))
    chord_hit = blocked[:n_chord].reshape(9, K, n - 1)  # the centre chord, then its ring
    chord_bad = _any(_any(chord_hit, axis=0), axis=1)
    if check_end:
        end_bad = _any(blocked[n_chord:].reshape(len(ends), -1), axis=1)[hop]
    else:
        end_bad = np.zeros(K, dtype=bool)

    idx = _clearance_index(n, cfg.n_clearance)
    sp = pts[:, idx]
    decided = ~(chord_bad | end_bad)  # chord-free arcs: the clearance decides
    if idx.size:
        slack, decided = _clearance_slack(cave, sp, need[:, idx], decided, hop)
        ok = decided & _all(slack >= -1e-6, axis=1)  # NaN counts as failure; 1 um for rounding
    else:
        slack, ok = np.zeros((K, 0)), decided
    decided = decided | (chord_bad & ~end_bad)  # (a new array: ok may be `decided` itself)
    ceiling_fail = np.zeros(K, dtype=bool)
    rows = (~ok & decided).nonzero()[0]
    if rows.size:
        ceiling_fail[rows] = _failed_at_roof(cave, chord_hit[:, rows], slack[rows], sp[rows])
    return ok, ceiling_fail, end_bad


def _clearance_slack(cave: CaveLike, sp, need, todo, hop):
    """Clearance minus need (m) at the samples ``sp`` (K, m, 3) of the arcs in ``todo``, and
    which arcs got it (the rest: NaN). The arcs of one hop are probed cheapest first; once
    one passes, the others of that hop are skipped (they cannot be chosen)."""
    K = len(sp)
    slack = np.full(need.shape, np.nan)
    probed = np.zeros(K, dtype=bool)
    won = np.zeros(hop[-1] + 1 if K else 0, dtype=bool)  # per hop: an arc passed
    todo = todo.copy()
    while True:
        cand = (todo & ~won[hop]).nonzero()[0]
        if cand.size == 0:
            return slack, probed
        first = cand[_group_starts(hop[cand])]
        need_first = need[first]
        # Only whether the clearance reaches `need` matters: cap the search just beyond it.
        cap = need_first.reshape(-1) + 0.05
        clear = np.asarray(cave.clearance(sp[first].reshape(-1, 3), upto=cap), dtype=float)
        slack_first = clear.reshape(first.size, -1) - need_first
        slack[first] = slack_first
        probed[first] = True
        todo[first] = False
        won[hop[first[_all(slack_first >= -1e-6, axis=1)]]] = True


@njit(cache=True, nogil=True, error_model="numpy")
def _arc_rays(start, target, u, left, vx, vz, t, g, r, zone_m, tol_m, margin_m, grid,
              ring, ends, reach):  # fmt: skip
    """Arc samples, the clearance each needs, and the segments to check, for K arcs.

    Samples (K, n, 3) (m): equal time steps (``grid``, n - 2 of them) plus one at each edge
    of the contact zones (about ``zone_m`` along the arc from launch and landing), so the
    required clearance (K, n) ramps over the zone and not over a whole chord of a long hop:
    from r - contact_tol at the contact points (the ends touch the floor) to r + margin,
    linearly in the distance to the nearer end over the zone.

    Segments (starts, ends) (9 K (n-1) + 81 H, 3): the centre chords between samples (K, n-1),
    then the ring of 8 chords around each, offset by the required clearance along
    cos(a) left + sin(a) up for the ring angles a (``ring`` (2, 8): their cosines and sines)
    (8, K, n-1), ring-major; then from each of the H ``ends``, rays to ``end + reach`` (81, 3).

    One pass instead of some forty array operations; the arithmetic (and so every number) is
    that of the numpy expressions: p = start + v tau, z -= (g / 2) tau^2 with tau = t frac
    and v = (u vx, vz); speeds hypot(vx, vz) and hypot(vx, vz - g t) (floored at 1e-9); up =
    chord x left normalised by max(|.|, 1e-12); norms summed (x^2 + y^2) + z^2.
    """
    K = start.shape[0]
    n = grid.shape[0] + 2
    m = K * (n - 1)
    H = ends.shape[0]
    E = reach.shape[0]
    pts = np.empty((K, n, 3))
    need = np.empty((K, n))
    seg_a = np.empty((9 * m + H * E, 3))
    seg_b = np.empty((9 * m + H * E, 3))
    frac = np.empty(n)
    v = np.empty(3)
    up = np.empty(3)
    for i in range(K):
        ti = t[i]
        v[0] = u[i, 0] * vx[i]
        v[1] = u[i, 1] * vx[i]
        v[2] = vz[i]
        tt = np.maximum(ti, 1e-9)
        s0 = np.maximum(np.hypot(vx[i], vz[i]), 1e-9)
        s1 = np.maximum(np.hypot(vx[i], vz[i] - g * ti), 1e-9)
        frac[: n - 2] = grid
        frac[n - 2] = np.minimum(np.maximum(zone_m / (s0 * tt), 0.0), 0.5)
        frac[n - 1] = 1.0 - np.minimum(np.maximum(zone_m / (s1 * tt), 0.0), 0.5)
        frac.sort()
        for j in range(n):
            tau = ti * frac[j]
            d0 = 0.0
            d1 = 0.0
            for k in range(3):
                p = start[i, k] + v[k] * tau
                if k == 2:
                    p -= 0.5 * g * (tau * tau)
                pts[i, j, k] = p
            for k in range(3):
                e0 = pts[i, j, k] - start[i, k]
                e1 = pts[i, j, k] - target[i, k]
                d0 += e0 * e0
                d1 += e1 * e1
            d_end = np.minimum(np.sqrt(d0), np.sqrt(d1))
            ramp = np.minimum(np.maximum(d_end / zone_m, 0.0), 1.0)
            need[i, j] = (r - tol_m) + (margin_m + tol_m) * ramp
        for j in range(n - 1):
            c0 = pts[i, j + 1, 0] - pts[i, j, 0]
            c1 = pts[i, j + 1, 1] - pts[i, j, 1]
            c2 = pts[i, j + 1, 2] - pts[i, j, 2]
            up[0] = c1 * left[i, 2] - c2 * left[i, 1]
            up[1] = c2 * left[i, 0] - c0 * left[i, 2]
            up[2] = c0 * left[i, 1] - c1 * left[i, 0]
            norm = np.maximum(np.sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]), 1e-12)
            for k in range(3):
                up[k] /= norm
            row = i * (n - 1) + j
            ra = np.maximum(need[i, j], 0.0)
            rb = np.maximum(need[i, j + 1], 0.0)
            for k in range(3):
                seg_a[row, k] = pts[i, j, k]
                seg_b[row, k] = pts[i, j + 1, k]
            for q in range(8):
                ring_row = m + q * m + row
                for k in range(3):
                    off = ring[0, q] * left[i, k] + ring[1, q] * up[k]
                    seg_a[ring_row, k] = off * ra + pts[i, j, k]
                    seg_b[ring_row, k] = off * rb + pts[i, j + 1, k]
    for h in range(H):
        for e in range(E):
            row = 9 * m + h * E + e
            for k in range(3):
                seg_a[row, k] = ends[h, k]
                seg_b[row, k] = ends[h, k] + reach[e, k]
    return pts, need, seg_a, seg_b


def _failed_at_roof(cave: CaveLike, hits, slack, sp):
    """For failed arcs: is the first failure on rock above the robot? On the first chord hit:
    yes if only ring chords above the centre chord met rock (the obstacle is above the
    robot). With no chord hit, at the worst clearance sample: yes if nearer the roof than the
    floor. ``hits`` (9, R, n-1): the centre chords' occlusion, then their rings'."""
    ring_hit = hits[1:]
    chord_hit = hits[0] | _any(ring_hit, axis=0)
    R = len(chord_hit)
    out = np.zeros(R, dtype=bool)
    has_hit = _any(chord_hit, axis=1)
    first = np.argmax(chord_hit, axis=1)
    h = ring_hit[:, np.arange(R), first].T  # (R, 8): the ring of the first hit chord
    above = _any(h & _RING_UP, axis=1) & ~_any(h & _RING_DOWN, axis=1)
    out[has_hit] = above[has_hit]
    only_pt = (~has_hit).nonzero()[0]
    if only_pt.size and slack.shape[1]:
        sl = slack[only_pt]
        worst = np.argmin(np.where(np.isnan(sl), -np.inf, sl), axis=1)
        p = sp[only_pt, worst]
        roof = np.asarray(cave.ceiling_z(p[:, :2]), dtype=float)
        floor = np.asarray(cave.floor_z(p[:, :2]), dtype=float)
        out[only_pt] = (roof - p[:, 2]) < (p[:, 2] - floor)
    return out


def rest_position(cave: CaveLike, xy: ArrayLike, radius_m: float = 0.15) -> np.ndarray:
    """Centre (N,3) of a robot resting on the floor (boulders included) over plan points xy."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
    z = np.asarray(cave.floor_z(xy), dtype=float) + radius_m
    return np.column_stack([xy, z])


def plan_hops(
    cave: CaveLike,
    start: ArrayLike,
    target: ArrayLike,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    g: float | None = None,
    config: HopConfig | None = None,
    target_on_floor: ArrayLike = True,
) -> HopPlan:
    """Plan K minimum-delta-v hops whose whole arc stays in the cave's free space.

    Args:
        cave: a `caveswarm.cave.Cave` (or anything with floor_z, ceiling_z, clearance,
            occluded).
        start, target: (K,3) robot centres (m). Floor targets must be resting positions
            (floor_z + r within ``floor_tol_m``); pass ``target_on_floor=False`` for a point
            in free space (a relay perch, a skylight rim).
        fuel_kg: (K,) propellant on board (default: the robot's full load).
        g: gravity (m/s^2); default from ``cave.spec.body``.

    Method: apex caps between the target height and the highest ceiling over the straight
    plan line (minus r and margin) give candidate arcs (the unconstrained optimum, arcs just
    under the lowest ceiling over the line, a ladder down to flat arcs, and three arcs steeper
    than the optimum for obstacles on the floor). Each is solved in closed form
    (`ballistic_min_dv`), repeats are dropped, candidates are sorted by delta-v per hop, and
    in stages the cheapest unchecked candidates of every unresolved hop (in the first stage
    up to the one likely to pass, see `_first_widths`; then `_stage_width`) are checked in one
    batched call: clearance >= r + margin (ramped in the contact zones) at the samples and no
    occlusion on the chords between them (see `_check_arcs`). The cheapest candidate passing
    is the hop.
    """
    robot = robot or SphereX()
    cfg = config or HopConfig()
    g = float(gravity_mps2(cave.spec.body) if g is None else g)  # type: ignore[attr-defined]
    start = _as_points(start, "start")
    target = _as_points(target, "target")
    if start.shape != target.shape:
        raise ConfigError("target", target.shape, f"must match start shape {start.shape}")
    K = len(start)
    r = robot.radius_m
    fuel = _fuel(fuel_kg, K, robot)
    if K > _PLAN_BLOCK:  # hops are planned one by one: blocks bound the temporaries
        on = np.broadcast_to(np.asarray(target_on_floor, dtype=bool), (K,))
        parts = [plan_hops(cave, start[sl], target[sl], fuel[sl], robot, g, cfg, on[sl])
                 for sl in (slice(lo, lo + _PLAN_BLOCK) for lo in range(0, K, _PLAN_BLOCK))]
        return HopPlan(*(np.concatenate([getattr(p, f.name) for p in parts])
                         for f in fields(HopPlan)))
    d, R, u = _geometry(start, target)
    dz = d[:, 2]
    left = u[:, _LEFT_PERM] * _LEFT_SIGN
    reason = np.zeros(K, dtype=np.int8)

    if isinstance(target_on_floor, bool):
        on_floor = np.full(K, target_on_floor)
    else:
        on_floor = np.broadcast_to(np.asarray(target_on_floor, dtype=bool), (K,))
    if on_floor.any():
        fz = np.asarray(cave.floor_z(target[:, :2]), dtype=float)
        off = on_floor & ~(np.abs(target[:, 2] - (fz + r)) <= cfg.floor_tol_m)
        reason[off] = _OFF_FLOOR

    h_lo, h_min, h_hi, ceil = _apex_range(cave, start, d, left, r, cfg, reason)
    free, cand, cost = _candidate_arcs(R, dz, h_lo, h_min, h_hi, g, cfg)
    order = np.argsort(cost, axis=1, kind="stable")

    chosen = np.full((4, K), np.nan)  # vx, vz, t and apex of the chosen arcs
    pending = reason == _OK
    any_ceiling = np.zeros(K, dtype=bool)
    any_tried = np.zeros(K, dtype=bool)
    n_live = np.add.reduce(np.isfinite(cost), axis=1)  # admissible candidates sort first
    done = np.zeros(K, dtype=np.int64)  # candidates checked (and failed) per hop
    width = _first_widths(start[:, 2], ceil, cand[1], cand[2], order, n_live, g, r, cfg)
    first = True
    while True:
        rows = (pending & (n_live > done)).nonzero()[0]
        if rows.size == 0:
            break
        done_rows = done[rows]
        n_left = n_live[rows] - done_rows
        if first:
            w = np.minimum(width[rows], n_left)
        else:
            w = np.minimum(_stage_width(rows.size, int(np.maximum.reduce(n_left))), n_left)
        # (row, step) pairs: the next w candidates of each row, cheapest first.
        pair = (np.arange(int(np.maximum.reduce(w))) < w[:, None]).nonzero()
        pr = rows[pair[0]]
        pc = order[pr, done_rows[pair[0]] + pair[1]]
        arc_vx, arc_vz, arc_t = cand[:3, pr, pc]
        ok, ceil_fail, end_bad = _check_arcs(
            cave, start[pr], target[pr], u[pr], left[pr],
            arc_vx, arc_vz, arc_t, g, r, cfg, check_end=first, hop=pair[0],
        )  # fmt: skip
        if end_bad.any():  # only in the first stage
            bad_rows = pr[end_bad]
            reason[bad_rows] = np.where(on_floor[bad_rows], _OFF_FLOOR, _BLOCKED)
            pending[bad_rows] = False
        any_tried[rows] = True
        any_ceiling[pr[ceil_fail]] = True
        hit = ok.nonzero()[0]
        hit = hit[_group_starts(pair[0][hit])]  # the cheapest that passed, per hop
        good = pr[hit]
        chosen[:, good] = cand[:, good, pc[hit]]
        pending[good] = False
        done[rows] += w
        first = False

    rest = pending.nonzero()[0]
    if rest.size:
        no_speed = ~any_tried[rest]
        free_fast = np.zeros(rest.size, dtype=bool)
        if no_speed.any():
            free_fast = np.hypot(free[0][rest], free[1][rest]) > cfg.max_launch_speed_mps
        reason[rest] = np.where(
            no_speed & free_fast,
            _SPEED,
            np.where(any_ceiling[rest] | ~any_tried[rest], _CEILING, _BLOCKED),
        )
    return _fill_plan(start, target, u, *chosen, reason, g, fuel, robot, cfg)


# Candidate checks per stage of `plan_hops` after the first, shared out among the hops left.
_STAGE_CHECKS = 16


def _first_widths(start_z, ceil, cvz, ct, order, n_live, g, r, cfg: HopConfig):
    """Candidates per hop (K,) checked in the first stage of `plan_hops`: up to the
    cheapest whose arc stays under the ceiling heights ``ceil`` (K, m) sampled over the plan
    line (minus r and margin), at most _STAGE_CHECKS.

    Only a guess of which candidate will pass (the arc check decides), but a good one: a
    long hop whose optimum rises into a roof lower over part of the line fails arc after
    arc, and checking the arcs up to the likely one now saves a whole later stage. The plan
    is the same either way: every cheaper candidate is checked too.
    """
    tau = ct[:, :, None] * _unit_grid(ceil.shape[1])  # (K, C, m): times over the line
    rise = cvz[:, :, None] * tau - (0.5 * g) * tau * tau
    room = ceil - (start_z + r + cfg.margin_m)[:, None]
    under = _all(rise <= room[:, None, :], axis=2)  # NaN arcs are never under
    under = under[np.arange(len(order))[:, None], order]  # in the order of cost
    under &= np.arange(order.shape[1]) < n_live[:, None]
    return np.minimum(under.argmax(axis=1), _STAGE_CHECKS - 1) + 1


def _stage_width(n_hops: int, n_left: int) -> int:
    """Candidates checked per hop in a later stage of `plan_hops` (``n_left``: most left).

    A stage costs a fixed round of numpy work and cave queries; each candidate costs its
    rays. So the few hops left check several candidates per stage (their clearance still
    one at a time, see `_clearance_slack`); many hops left, one each. The plan is the same
    either way: the cheapest passing candidate wins.
    """
    return max(1, min(n_left, _STAGE_CHECKS // n_hops))


def _apex_range(cave: CaveLike, start, d, left, r, cfg: HopConfig, reason):
    """Bounds (h_lo, h_min, h_hi) (K,) of the apex cap above the launch (m) and the ceiling
    heights (K, n_line_samples) over the line they come from (m); marks hops off
    the cave's plan (BLOCKED) and under too low a ceiling (CEILING_TOO_LOW) in ``reason``.

    Ceiling over two lines beside the straight plan line at the robot's half-width (arched
    roofs are lower off-centre, so these bound the line between them); NaN where a line
    leaves the cave footprint. Only a first guess of the apex cap: the arc check decides.
    h_lo: the target height (or the launch's); h_min / h_hi: under the lowest / highest
    ceiling over the line, minus r, margin and the faceting allowance."""
    K = len(start)
    m = cfg.n_line_samples
    line = start[:, None, :2] + d[:, None, :2] * _unit_grid(m)[None, :, None]
    side = left[:, None, :2] * (r + cfg.margin_m) * _PLUS_MINUS  # (K, 2, 2): +side, -side
    lines = line[:, None] + side[:, :, None, :]  # (K, 2, m, 2)
    ceil = np.asarray(cave.ceiling_z(lines.reshape(-1, 2)), dtype=float).reshape(K, 2, m)
    ceil = np.minimum(ceil[:, 0], ceil[:, 1])  # (NaN where either side leaves the cave)
    gone = np.isnan(ceil)
    reason[(reason == _OK) & _any(gone, axis=1)] = _BLOCKED
    ceil = np.where(gone, -np.inf, ceil) - cfg.ceiling_allowance_m
    top = np.array([np.maximum.reduce(ceil, axis=1), np.minimum.reduce(ceil, axis=1)])
    h_hi, h_min = top - r - cfg.margin_m - start[:, 2]
    h_lo = np.maximum(d[:, 2], 0.0)
    reason[(reason == _OK) & (h_hi < h_lo - 1e-9)] = _CEILING
    return h_lo, h_min, h_hi, ceil


def _candidate_arcs(R, dz, h_lo, h_min, h_hi, g, cfg: HopConfig):
    """Candidate arcs of K hops: the free optimum (vx, vz, apex) (K,), the candidates'
    vx, vz, t and apex as one array (4, K, C + 3) and their launch speed as a cost (inf: not
    admissible).

    Caps: the optimum under h_hi; just under the lowest ceiling (faceted arched roofs are a
    few cm closer to the apex than straight above it); a ladder down to the flattest arc;
    then three arcs steeper than the optimum, up to the ceiling, to clear floor obstacles."""
    K, C = len(R), cfg.n_candidates
    caps = np.empty((K, C + 3))
    caps[:, 0] = h_hi
    near = np.maximum(h_min[:, None] - _NEAR_DROP_M, h_lo[:, None])
    np.minimum(near, h_hi[:, None], out=caps[:, 1:4])
    caps[:, 4:C] = h_lo[:, None] + (h_hi - h_lo)[:, None] * _ladder_frac(C)
    np.maximum(caps[:, :C], (h_lo + 1e-6 * (R > 0))[:, None], out=caps[:, :C])
    free = _free_arc(R, dz, g)
    vx_f, vz_f, apex_f = free
    t_f = _flight_time(vz_f, dz, g)
    caps[:, C:] = apex_f[:, None] + (h_hi - apex_f)[:, None] * _STEEP_FRAC
    # As `_ballistic`: the capped arc where the optimum rises above the cap, and always for
    # the steep arcs (exact caps).
    Rc, dzc = R[:, None], dz[:, None]
    vx_c, vz_c, t_c = _capped_arc(Rc, dzc, caps, g)
    limited = apex_f[:, None] > caps
    limited[:, C:] = True
    cand = np.where(limited, np.array([vx_c, vz_c, t_c, np.maximum(caps, 0.0)]),
                    np.array([vx_f, vz_f, t_f, apex_f])[:, :, None])  # fmt: skip
    ok = _arc_feasible(Rc, dzc, caps, cand[2])
    ok[:, C:] &= (apex_f < h_hi)[:, None]
    v0 = np.hypot(cand[0], cand[1])
    ok &= v0 <= cfg.max_launch_speed_mps
    # Repeats: every cap at or above the optimum's apex gives the free optimum, and equal
    # caps give equal arcs. A repeat passes or fails its check exactly as its first
    # admissible copy, which sorts first (equal cost, and the sort is stable): checking it
    # again would only cost time.
    arc = np.where(limited, caps, np.inf)
    same = arc[:, :, None] == arc[:, None, :]  # [k, i, j]
    repeat = _any(same & _earlier(caps.shape[1]) & ok[:, None, :], axis=2)
    return free, cand, np.where(ok & ~repeat, v0, np.inf)


@lru_cache(maxsize=4)
def _earlier(n: int) -> np.ndarray:
    """(n, n) bool: [i, j] is j < i (read-only)."""
    return _frozen(np.tri(n, k=-1, dtype=bool))


# ----------------------------------------------------------------------------- execution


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
    ``launch_noise`` (K, 4)). Ballistic flight in uniform gravity: p(t) = p0 + v t - (g/2) t^2
    z_hat, landing on the plane of the target height on the descending branch, t = (v_z +
    sqrt(v_z^2 - 2 g (z_T - z_0))) / g (the apex time where it never gets that high). With
    ``mid_course``, at ``mcc_at_frac`` of the planned time T_p a burn re-aims at the target for
    the planned arrival (fixed-time ballistic targeting: v = (p_T - p_c + (g/2) T^2 z_hat) / T,
    T = T_p - t_c), with an error of 1 sigma = mcc_frac |dv| + mcc_floor split evenly over the
    three axes (normals ``mcc_noise[:, :3]``)."""
    K = start.shape[0]
    land = np.empty((K, 3))
    v_end = np.empty((K, 3))
    v_act = np.empty((K, 3))
    dv_mcc = np.zeros(K)
    t_total = np.empty(K)
    a = 0.5 * g
    for i in range(K):
        _perturb_one(v0[i], launch_noise[i], speed_frac, pointing_rad, 0.0, v_act[i])
        z_t = target[i, 2]
        if mid_course:
            tc = mcc_at_frac * t_plan[i]
            pc = start[i] + v_act[i] * tc
            pc[2] -= 0.5 * g * (tc * tc)
            T = np.maximum(t_plan[i] - tc, 1e-9)
            v_req = (target[i] - pc) / T
            v_req[2] += 0.5 * g * T
            vc = v_act[i].copy()
            vc[2] -= g * tc
            dv = v_req - vc
            dv_mcc[i] = np.sqrt((dv[0] * dv[0] + dv[1] * dv[1]) + dv[2] * dv[2])
            sig = mcc_frac * dv_mcc[i] + mcc_floor
            v_new = v_req + mcc_noise[i, :3] * (sig / _SQRT3)
            p, v, t0 = pc, v_new, tc
        else:
            p, v, t0 = start[i], v_act[i], 0.0
        disc = v[2] * v[2] - 4 * a * (z_t - p[2])
        t = (v[2] + np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
        for k in range(3):
            land[i, k] = p[k] + v[k] * t
            v_end[i, k] = v[k]
        land[i, 2] -= 0.5 * g * (t * t)
        v_end[i, 2] -= g * t
        t_total[i] = t0 + t if mid_course else t
    return land, v_end, v_act, dv_mcc, t_total


@njit(cache=True, nogil=True)
def _perturb_one(v, n, frac, angle, floor, out):
    """Velocity v (3,) with a relative magnitude error (1 sigma ``frac``, normal n[0]), plus
    ``floor`` n[3], and a pointing error perpendicular to it (1 sigma ``angle`` rad per axis,
    normals n[1], n[2], about any basis: the error is isotropic about v), into out (3,)."""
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
    mag = speed * (1.0 + frac * n[0]) + floor * n[3]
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
    (4 + 4 normals per hop, drawn for every row so the stream does not depend on feasibility).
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
    all_ok = bool(_all(ok, 0))
    if all_ok:
        v0p, tp = plan.v0_vec, plan.t_flight_s
    else:
        v0p = np.where(ok[:, None], plan.v0_vec, 0.0)
        tp = np.where(ok, plan.t_flight_s, 0.0)
    # Launch, then correction normals: drawn always, the same stream with or without MCC.
    launch_noise, mcc_noise = rng.standard_normal((2, K, 4))
    land, v_end, v_act, dv_mcc, t_total = _fly(
        plan.start, plan.target, v0p, tp, launch_noise, mcc_noise, float(g), noise.speed_frac,
        noise.pointing_rad, noise.mcc_frac, noise.mcc_floor_mps, mid_course, mcc_at_frac,
    )  # fmt: skip
    v_land = _norm3(v_end)
    dv_brake, impact = _brake(v_land, cfg)
    dv_launch = _norm3(v_act)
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


# ----------------------------------------------------------------------------- skylight


def _shaft_move(H, g, fuel_kg, robot, mode, speed_mps, powered_mode, powered):
    """Shared body of the shaft moves: ``powered(H, g, a) -> (t_s, dv_mps)`` for the
    full-thrust mode, hover at constant speed otherwise; rocket equation for the propellant."""
    robot = robot or SphereX()
    H = np.asarray(H, dtype=float)
    fuel = np.asarray(robot.propellant_kg if fuel_kg is None else fuel_kg, dtype=float)
    m0 = robot.dry_mass_kg + fuel
    a = robot.thrust_n / m0
    if mode == powered_mode:
        with np.errstate(invalid="ignore", divide="ignore"):
            t, dv = powered(H, g, a)
    elif mode == "hover":
        if not speed_mps > 0:
            raise ConfigError("speed_mps", speed_mps, "must be > 0")
        t = H / speed_mps
        dv = g * t
    else:
        raise ConfigError("mode", mode, f"must be '{powered_mode}' or 'hover'")
    prop = propellant_for_delta_v_kg(robot.isp_s, m0, dv)
    return {
        "t_s": np.asarray(t, dtype=float),
        "dv_mps": np.asarray(dv, dtype=float),
        "propellant_kg": np.asarray(prop, dtype=float),
        "feasible": np.asarray((a > g) & (prop <= fuel), dtype=bool),
    }


def _drop_and_brake(H, g, a):
    v = np.sqrt(2.0 * g * H * (a - g) / a)
    t_burn = v / (a - g)
    return v / g + t_burn, a * t_burn


def _burn_coast(H, g, a):
    t_burn = np.sqrt(2.0 * g * H / (a * (a - g)))
    return t_burn + (a - g) * t_burn / g, a * t_burn


def skylight_descent(
    depth_m: ArrayLike,
    g: float,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    mode: str = "drop_and_brake",
    speed_mps: float = 1.0,
) -> dict[str, np.ndarray]:
    """Cost of descending a vertical shaft of ``depth_m`` (m) from rest to rest.

    - "drop_and_brake": free fall, then a full-thrust braking burn (acceleration a = T / m0,
      ASSUMPTION: mass change during the short burn neglected). Braking starts at height
      g H / a, the speed there is v = sqrt(2 g H (a - g) / a); burn time v / (a - g);
      delta-v a * t_burn (thrust integrated, gravity loss included).
    - "hover": descend at constant ``speed_mps`` with thrust equal to weight (accel/decel
      phases neglected): t = H / v, delta-v = g t (hover, FACTS.md rocket-equation hover).

    Returns dict of arrays: ``t_s``, ``dv_mps``, ``propellant_kg``, ``feasible`` (thrust above
    weight and enough fuel).
    """
    return _shaft_move(
        depth_m, g, fuel_kg, robot, mode, speed_mps, "drop_and_brake", _drop_and_brake
    )


def skylight_ascent(
    height_m: ArrayLike,
    g: float,
    fuel_kg: ArrayLike | None = None,
    robot: SphereX | None = None,
    mode: str = "burn_coast",
    speed_mps: float = 1.0,
) -> dict[str, np.ndarray]:
    """Cost of climbing ``height_m`` (m) up a shaft, from rest to rest at the top.

    - "burn_coast": full-thrust burn then coast to zero speed at the top: burn time
      sqrt(2 g H / (a (a - g))), delta-v sqrt(2 g H a / (a - g)) (-> sqrt(2 g H) as a -> inf).
    - "hover": climb at constant ``speed_mps``, delta-v g H / v.
    Same keys as `skylight_descent`. The lateral step onto the rim is a separate small hop.
    """
    return _shaft_move(height_m, g, fuel_kg, robot, mode, speed_mps, "burn_coast", _burn_coast)
