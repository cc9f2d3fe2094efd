"""Hop plans: settings, refusal reasons, the plan record, its costs, and the analytic planner.

Model (see docs/model/physics.md for every assumption):
- The robot is a point mass carrying a sphere of radius r; positions are sphere centres (m).
- Launch and braking burns are impulsive (burn times of a few tenths of a second against flight
  times of seconds); gravity losses during the burns are neglected. No atmosphere (Mars' thin
  air is neglected; Earth drag too: an ASSUMPTION stated in the docs).
- Propellant by the rocket equation on the summed delta-v of one hop (launch + mid-course +
  braking), which equals burning them one after another.

Everything is vectorised over K hops (structure of arrays). The arcs come from
`physics.ballistics`; the mesh-checked planner is `physics.hop_planner`, the flight
`physics.hop_flight`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.ballistics import arc_vz_mps, free_arc, min_speed_arc
from caveswarm.physics.body import SphereX
from caveswarm.physics.rocket import propellant_for_delta_v_kg

__all__ = [
    "CaveLike",
    "HopConfig",
    "HopPlan",
    "Infeasible",
    "plan_hops_analytic",
    "rest_position",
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
        return HopPlan(
            *(
                rows[:, col] if dtype is None else rows[:, col].astype(dtype)
                for _, col, dtype in _PACKED
            )
        )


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
    vz_land = arc_vz_mps(vz, t, g)
    v_land = np.hypot(vx, vz_land)
    v0 = np.hypot(vx, vz)
    dv_brake, impact = _brake(v_land, cfg)
    dv_total = v0 + dv_brake
    m0 = robot.dry_mass_kg + np.asarray(fuel_kg, dtype=float)
    prop = propellant_for_delta_v_kg(robot.isp_s, m0, dv_total)
    hard = impact > cfg.max_safe_impact_mps
    return v0, v_land, dv_brake, dv_total, prop, hard


def _fill_plan(start, target, u, vx, vz, t, apex, reason, g, fuel_kg, robot, cfg) -> HopPlan:
    v0, v_land, dv_brake, dv_total, prop, hard = _landing_costs(vx, vz, t, g, fuel_kg, robot, cfg)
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
    bad = ~((f >= 0.0) & (f < np.inf))  # negative, infinite or NaN
    if bad.any():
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
    vx, vz, t, apex, ok = min_speed_arc(R, d[:, 2], np.broadcast_to(cap, (K,)), g)
    reason = np.where(ok, _OK, _CEILING).astype(np.int8)
    v0 = np.hypot(vx, vz)
    fast = ok & (v0 > cfg.max_launch_speed_mps)
    if fast.any():
        vxf, vzf, _ = free_arc(R, d[:, 2], float(g))
        free_fast = np.hypot(vxf, vzf) > cfg.max_launch_speed_mps
        reason[fast] = np.where(free_fast[fast], _SPEED, _CEILING)
    return _fill_plan(start, target, u, vx, vz, t, apex, reason, g, fuel, robot, cfg)


def rest_position(cave: CaveLike, xy: ArrayLike, radius_m: float = 0.15) -> np.ndarray:
    """Centre (N,3) of a robot resting on the floor (boulders included) over plan points xy."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
    z = np.asarray(cave.floor_z(xy), dtype=float) + radius_m
    return np.column_stack([xy, z])
