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

from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np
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


def _ballistic(range_m, dz_m, max_apex_m, g, exact=False):
    """Min-speed arc components (vx, vz, t, apex, feasible); see `ballistic_min_dv`.

    ``exact``: return the arc whose apex is exactly the cap even when the optimum is lower
    (the steeper, costlier arcs that clear floor obstacles)."""
    R = np.abs(np.asarray(range_m, dtype=float))
    dz = np.asarray(dz_m, dtype=float)
    cap = np.asarray(max_apex_m, dtype=float)
    R, dz, cap = np.broadcast_arrays(R, dz, cap)
    g = float(g)
    L = np.hypot(R, dz)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Unconstrained optimum in closed form (tan(theta) = (dz + L) / R):
        # vz^2 = g (dz + L)^2 / (2 L), vx^2 = g R^2 / (2 L), apex = (dz + L)^2 / (4 L).
        apex_free = np.where(L > 0.0, (dz + L) ** 2 / (4.0 * L), 0.0)
        vz_free = np.sqrt(np.where(L > 0.0, g * (dz + L) ** 2 / (2.0 * L), 0.0))
        vx_free = np.sqrt(np.where(L > 0.0, g * R**2 / (2.0 * L), 0.0))
        # Ceiling-limited arc: apex exactly at the cap, landing on the descending branch.
        # (On the descending branch apex grows with launch angle while speed falls towards the
        # optimum, so the cheapest admissible arc touches the cap.)
        vz_cap = np.sqrt(2.0 * g * np.maximum(cap, 0.0))
        t_cap = (vz_cap + np.sqrt(np.maximum(vz_cap**2 - 2.0 * g * dz, 0.0))) / g
        vx_cap = np.where(t_cap > 0.0, R / t_cap, 0.0)
    limited = (apex_free > cap) | exact
    vx = np.where(limited, vx_cap, vx_free)
    vz = np.where(limited, vz_cap, vz_free)
    apex = np.where(limited, np.maximum(cap, 0.0), apex_free)
    t = (vz + np.sqrt(np.maximum(vz**2 - 2.0 * g * dz, 0.0))) / g
    # Apex must reach the target height (tolerance for caps computed equal to dz); a zero
    # apex over level ground would need infinite speed.
    feasible = (cap >= np.maximum(dz, 0.0) - 1e-9) & ((t > 0.0) | (R == 0.0))
    return vx, vz, t, apex, feasible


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
        return self.reason == Infeasible.OK

    def reason_names(self) -> list[str]:
        """Reason of each row as a name, for tables and logs."""
        return [Infeasible(int(r)).name for r in self.reason]


def _as_points(a: ArrayLike, name: str) -> np.ndarray:
    p = np.atleast_2d(np.asarray(a, dtype=float))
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
    """Landing speed, braking dv, total dv, propellant, hard-landing flag (rocket equation)."""
    vz_land = vz - g * t
    v_land = np.hypot(vx, vz_land)
    v0 = np.hypot(vx, vz)
    dv_brake, impact = _brake(v_land, cfg)
    dv_total = v0 + dv_brake
    m0 = robot.dry_mass_kg + np.asarray(fuel_kg, dtype=float)
    prop = propellant_for_delta_v_kg(robot.isp_s, m0, dv_total)
    hard = impact > cfg.max_safe_impact_mps
    return v_land, dv_brake, dv_total, prop, hard


def _fill_plan(start, target, u, vx, vz, t, apex, reason, g, fuel_kg, robot, cfg) -> HopPlan:
    v_land, dv_brake, dv_total, prop, hard = _landing_costs(vx, vz, t, g, fuel_kg, robot, cfg)
    v0_vec = u * vx[:, None]
    v0_vec[:, 2] = vz
    reason = reason.copy()
    geo_ok = reason == Infeasible.OK
    over = geo_ok & (prop > np.asarray(fuel_kg, dtype=float) + 1e-12)
    reason[over] = Infeasible.NOT_ENOUGH_PROPELLANT
    bad = ~geo_ok  # keep costs of propellant-limited hops: the world may want to show them
    nan = np.nan

    def m(a):
        return np.where(bad, nan, a)

    v0_vec[bad] = nan
    return HopPlan(
        start=start,
        target=target,
        v0_vec=v0_vec,
        v0_mps=m(np.hypot(vx, vz)),
        angle_rad=m(np.arctan2(vz, vx)),
        t_flight_s=m(t),
        apex_m=m(apex),
        landing_speed_mps=m(v_land),
        dv_launch_mps=m(np.hypot(vx, vz)),
        dv_brake_mps=m(dv_brake),
        dv_total_mps=m(dv_total),
        propellant_kg=m(prop),
        hard_landing=np.where(bad, False, hard),
        reason=reason,
    )


def _geometry(start, target):
    d = target - start
    R = np.hypot(d[:, 0], d[:, 1])
    u = np.zeros_like(d)
    safe = R > 0.0
    u[safe, 0] = d[safe, 0] / R[safe]
    u[safe, 1] = d[safe, 1] / R[safe]
    u[~safe, 0] = 1.0  # vertical hop: any horizontal direction, velocity has no x-y part
    return d, R, u


def _fuel(fuel_kg, K, robot: SphereX) -> np.ndarray:
    if fuel_kg is None:
        return np.full(K, robot.propellant_kg)
    f = np.broadcast_to(np.asarray(fuel_kg, dtype=float), (K,)).copy()
    if np.any(f < 0.0) or np.any(~np.isfinite(f)):
        raise ConfigError("fuel_kg", f[(f < 0) | ~np.isfinite(f)][:3].tolist(), "must be >= 0")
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
    reason = np.where(ok, Infeasible.OK, Infeasible.CEILING_TOO_LOW).astype(np.int8)
    v0 = np.hypot(vx, vz)
    fast = ok & (v0 > cfg.max_launch_speed_mps)
    if fast.any():
        vxf, vzf, _, _, _ = _ballistic(R, d[:, 2], np.inf, g)
        free_fast = np.hypot(vxf, vzf) > cfg.max_launch_speed_mps
        reason[fast] = np.where(free_fast[fast], Infeasible.SPEED_LIMIT, Infeasible.CEILING_TOO_LOW)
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
    t = t_flight_s[:, None] * np.broadcast_to(s, (len(t_flight_s), s.shape[-1]))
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


def _check_arcs(cave: CaveLike, start, target, u, vx, vz, t, g, r, cfg, check_end=False):
    """Check arcs against the mesh. Returns (ok, ceiling_fail, end_bad), bool arrays (K,);
    ``ceiling_fail`` marks failed arcs whose first failure is on rock above the robot;
    ``end_bad`` (only with ``check_end``) marks targets where a resting robot would overlap
    rock (within r - contact_tol of it), e.g. beside a boulder.

    The swept robot ball is checked with occlusion rays on the chords between samples: the
    centre chord and a ring of 8 chords offset perpendicular to it by the required clearance,
    which certifies that free ball to within the ring's gaps (~1 cm on a boulder); and
    with exact ``cave.clearance`` at ``n_clearance`` interior samples.
    """
    K = len(start)
    v = u * vx[:, None]
    v[:, 2] = vz
    n = cfg.n_samples
    # Equal time steps plus one sample at each edge of the contact zones (about
    # contact_zone_m along the arc from launch and landing), so the required clearance ramps
    # over the zone and not over a whole chord of a long hop.
    speed0 = np.maximum(np.hypot(vx, vz), 1e-9)
    speed1 = np.maximum(np.hypot(vx, vz - g * t), 1e-9)
    tt = np.maximum(t, 1e-9)
    fa = np.clip(cfg.contact_zone_m / (speed0 * tt), 0.0, 0.5)
    fb = 1.0 - np.clip(cfg.contact_zone_m / (speed1 * tt), 0.0, 0.5)
    grid = np.broadcast_to(np.linspace(0.0, 1.0, n - 2), (K, n - 2))
    frac = np.sort(np.column_stack([grid, fa, fb]), axis=1)
    pts = arc_points(start, v, t, g, n, frac)
    # The ends touch the floor: required clearance ramps up over the contact zone.
    d_end = np.minimum(
        np.linalg.norm(pts - start[:, None, :], axis=2),
        np.linalg.norm(pts - target[:, None, :], axis=2),
    )
    ramp = np.clip(d_end / cfg.contact_zone_m, 0.0, 1.0)
    need = (r - cfg.contact_tol_m) + (cfg.margin_m + cfg.contact_tol_m) * ramp

    a, b = pts[:, :-1], pts[:, 1:]
    chord = b - a
    side = np.zeros((K, 3))
    side[:, 0], side[:, 1] = -u[:, 1], u[:, 0]
    up = np.cross(chord, side[:, None, :])  # forward x left = up
    up /= np.maximum(np.linalg.norm(up, axis=2, keepdims=True), 1e-12)
    ang = np.arange(8) * (np.pi / 4.0)
    ring = (
        np.cos(ang)[None, None, :, None] * side[:, None, None, :]
        + np.sin(ang)[None, None, :, None] * up[:, :, None, :]
    )  # (K, n-1, 8, 3)
    rad_a = np.maximum(need[:, :-1], 0.0)[:, :, None, None]
    rad_b = np.maximum(need[:, 1:], 0.0)[:, :, None, None]
    ra = np.concatenate([a[:, :, None, :], a[:, :, None, :] + ring * rad_a], axis=2)
    rb = np.concatenate([b[:, :, None, :], b[:, :, None, :] + ring * rad_b], axis=2)
    hit = np.asarray(cave.occluded(ra.reshape(-1, 3), rb.reshape(-1, 3))).reshape(K, n - 1, 9)
    chord_hit = hit.any(axis=2)  # (K, n-1)

    end_bad = np.zeros(K, dtype=bool)
    if check_end:
        # A resting robot at the target must not overlap rock (a boulder or wall beside it):
        # rays of length r - contact_tol from the target centre: straight down and 16
        # azimuths at -60, -40, -20, 0 and +40 deg (they stay clear of a flat floor r below;
        # the steep ones catch a robot perched on the flank of a boulder).
        dirs = _END_RAYS
        reach = (r - cfg.contact_tol_m) * dirs
        ta = np.repeat(target, len(dirs), axis=0)
        tb = ta + np.tile(reach, (K, 1))
        end_bad = np.asarray(cave.occluded(ta, tb)).reshape(K, -1).any(axis=1)
    m = min(cfg.n_clearance, n - 2)
    idx = np.round(np.linspace(0, n - 1, m + 2)[1:-1]).astype(int)
    if idx.size:
        sp = pts[:, idx]
        # Only whether the clearance reaches `need` matters: cap the search just beyond it.
        cap = need[:, idx].reshape(-1) + 0.05
        clear = np.asarray(cave.clearance(sp.reshape(-1, 3), upto=cap), dtype=float).reshape(K, -1)
        slack = clear - need[:, idx]
        fail_pt = ~(slack >= -1e-6)  # NaN counts as failure; 1 um for rounding
    else:
        fail_pt = np.zeros((K, 0), dtype=bool)
    bad_pt = fail_pt.any(axis=1)
    ok = ~bad_pt & ~chord_hit.any(axis=1) & ~end_bad
    ceiling_fail = np.zeros(K, dtype=bool)
    rows = np.flatnonzero(~ok & ~end_bad)
    if rows.size:
        # Where did it fail first? On the first chord hit: the roof's if only ring chords
        # above the centre chord met rock (the obstacle is above the robot). With no chord
        # hit, at the worst clearance sample: the roof's if nearer the roof than the floor.
        has_hit = chord_hit[rows].any(axis=1)
        first = np.argmax(chord_hit[rows], axis=1)
        h = hit[rows, first]  # (R, 9): centre, then ring
        up = (np.sin(ang) > 0.3)[None, :]
        down = (np.sin(ang) < -0.3)[None, :]
        above = (h[:, 1:] & up).any(axis=1) & ~(h[:, 1:] & down).any(axis=1)
        ceiling_fail[rows[has_hit]] = above[has_hit]
        only_pt = rows[~has_hit]
        if only_pt.size and idx.size:
            sl = slack[only_pt]
            worst = np.argmin(np.where(np.isnan(sl), -np.inf, sl), axis=1)
            p = sp[only_pt, worst]
            roof = np.asarray(cave.ceiling_z(p[:, :2]), dtype=float)
            floor = np.asarray(cave.floor_z(p[:, :2]), dtype=float)
            ceiling_fail[only_pt] = (roof - p[:, 2]) < (p[:, 2] - floor)
    return ok, ceiling_fail, end_bad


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
    (`ballistic_min_dv`), candidates are sorted by delta-v per hop, and in stages the cheapest
    unchecked candidate of every unresolved hop is checked in one batched call: clearance >=
    r + margin (ramped in the contact zones) at the samples and no occlusion on the
    chords between them (see `_check_arcs`). The first candidate passing is the hop.
    """
    robot = robot or SphereX()
    cfg = config or HopConfig()
    if g is None:
        g = gravity_mps2(cave.spec.body)  # type: ignore[attr-defined]
    start = _as_points(start, "start")
    target = _as_points(target, "target")
    if start.shape != target.shape:
        raise ConfigError("target", target.shape, f"must match start shape {start.shape}")
    K = len(start)
    r = robot.radius_m
    fuel = _fuel(fuel_kg, K, robot)
    d, R, u = _geometry(start, target)
    dz = d[:, 2]
    reason = np.zeros(K, dtype=np.int8)

    on_floor = np.broadcast_to(np.asarray(target_on_floor, dtype=bool), (K,))
    if on_floor.any():
        fz = np.asarray(cave.floor_z(target[:, :2]), dtype=float)
        off = on_floor & ~(np.abs(target[:, 2] - (fz + r)) <= cfg.floor_tol_m)
        reason[off] = Infeasible.TARGET_NOT_ON_FLOOR

    # Ceiling over two lines beside the straight plan line at the robot's half-width (arched
    # roofs are lower off-centre, so these bound the line between them); NaN where a line
    # leaves the cave footprint. Only a first guess of the apex cap: the arc check decides.
    m = cfg.n_line_samples
    s = np.linspace(0.0, 1.0, m)
    line = start[:, None, :2] + d[:, None, :2] * s[None, :, None]
    side = np.column_stack([-u[:, 1], u[:, 0]]) * (r + cfg.margin_m)
    lines = np.stack([line + side[:, None, :], line - side[:, None, :]], axis=1)
    ceil = np.asarray(cave.ceiling_z(lines.reshape(-1, 2)), dtype=float).reshape(K, 2, m)
    ceil = ceil.min(axis=1)
    off_plan = np.isnan(ceil).any(axis=1)
    reason[(reason == 0) & off_plan] = Infeasible.BLOCKED
    ceil = np.where(np.isnan(ceil), -np.inf, ceil) - cfg.ceiling_allowance_m
    h_hi = ceil.max(axis=1) - r - cfg.margin_m - start[:, 2]
    h_min = ceil.min(axis=1) - r - cfg.margin_m - start[:, 2]
    h_lo = np.maximum(dz, 0.0)
    reason[(reason == 0) & (h_hi < h_lo - 1e-9)] = Infeasible.CEILING_TOO_LOW

    # Candidate apex caps (K, C): optimum under h_hi, under the lowest ceiling, then a ladder.
    # Just under the lowest ceiling first: faceted arched roofs are a few cm closer to the
    # apex than straight above it; then a ladder down to the flattest arc.
    C = cfg.n_candidates
    frac = np.linspace(1.0, 0.0, C - 3)[1:] ** 1.5  # denser near low arcs, which tight tubes need
    ladder = h_lo[:, None] + (h_hi - h_lo)[:, None] * frac[None, :]
    near = np.clip(h_min[:, None] - np.array([0.0, 0.05, 0.15])[None, :], h_lo[:, None], None)
    caps = np.column_stack([h_hi, np.minimum(near, h_hi[:, None]), ladder])
    caps = np.maximum(caps, h_lo[:, None] + 1e-6 * (R[:, None] > 0))
    # Steeper arcs than the optimum, up to the ceiling, to clear floor obstacles.
    _, _, _, apex_free, _ = _ballistic(R, dz, np.inf, g)
    steep = apex_free[:, None] + (h_hi - apex_free)[:, None] * np.array([1 / 3, 2 / 3, 1.0])
    exact = np.zeros((K, caps.shape[1] + 3), dtype=bool)
    exact[:, caps.shape[1] :] = True
    caps = np.column_stack([caps, steep])
    Rb = np.broadcast_to(R[:, None], caps.shape)
    dzb = np.broadcast_to(dz[:, None], caps.shape)
    cvx, cvz, ct, capex, cok = _ballistic(Rb, dzb, caps, g, exact=exact)
    cok &= ~exact | (apex_free[:, None] < h_hi[:, None])
    C = caps.shape[1]
    cv0 = np.hypot(cvx, cvz)
    cok &= cv0 <= cfg.max_launch_speed_mps
    cost = np.where(cok, cv0, np.inf)
    order = np.argsort(cost, axis=1, kind="stable")

    vx = np.full(K, np.nan)
    vz = np.full(K, np.nan)
    tt = np.full(K, np.nan)
    apex = np.full(K, np.nan)
    pending = reason == 0
    any_ceiling = np.zeros(K, dtype=bool)
    any_tried = np.zeros(K, dtype=bool)
    for j in range(C):
        rows = np.flatnonzero(pending)
        if rows.size == 0:
            break
        c = order[rows, j]
        live = np.isfinite(cost[rows, c])
        rows, c = rows[live], c[live]
        if rows.size == 0:
            break
        ok, ceil_fail, end_bad = _check_arcs(
            cave, start[rows], target[rows], u[rows],
            cvx[rows, c], cvz[rows, c], ct[rows, c], g, r, cfg, check_end=(j == 0),
        )  # fmt: skip
        if end_bad.any():
            bad_rows = rows[end_bad]
            reason[bad_rows] = np.where(
                on_floor[bad_rows], Infeasible.TARGET_NOT_ON_FLOOR, Infeasible.BLOCKED
            )
            pending[bad_rows] = False
        any_tried[rows] = True
        any_ceiling[rows] |= ceil_fail
        good = rows[ok]
        vx[good], vz[good] = cvx[good, c[ok]], cvz[good, c[ok]]
        tt[good], apex[good] = ct[good, c[ok]], capex[good, c[ok]]
        pending[good] = False

    left = np.flatnonzero(pending)
    if left.size:
        no_speed = ~any_tried[left]
        free_fast = np.zeros(left.size, dtype=bool)
        if no_speed.any():
            fvx, fvz, _, _, _ = _ballistic(R[left], dz[left], np.inf, g)
            free_fast = np.hypot(fvx, fvz) > cfg.max_launch_speed_mps
        reason[left] = np.where(
            no_speed & free_fast,
            Infeasible.SPEED_LIMIT,
            np.where(
                any_ceiling[left] | ~any_tried[left], Infeasible.CEILING_TOO_LOW, Infeasible.BLOCKED
            ),  # fmt: skip
        )
    return _fill_plan(start, target, u, vx, vz, tt, apex, reason, g, fuel, robot, cfg)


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


def _perturb(v: np.ndarray, rng: np.random.Generator, frac: float, angle: float, floor: float):
    """v (K,3) with relative magnitude error and perpendicular pointing error."""
    K = len(v)
    n = rng.standard_normal((K, 4))
    speed = np.linalg.norm(v, axis=1)
    # Two unit vectors perpendicular to v (any basis; pointing error is isotropic about v).
    vhat = np.where(speed[:, None] > 0, v / np.where(speed > 0, speed, 1.0)[:, None], [0, 0, 1.0])
    helper = np.where(np.abs(vhat[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(vhat, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(vhat, e1)
    mag = speed * (1.0 + frac * n[:, 0]) + floor * n[:, 3]
    perp = speed * angle
    return vhat * mag[:, None] + (e1 * n[:, 1:2] + e2 * n[:, 2:3]) * perp[:, None]


def _land_on_plane(p, v, z_plane, g):
    """Time (K,) to reach z_plane on the descending branch; apex time if it never gets there."""
    a = 0.5 * g
    disc = v[:, 2] ** 2 - 4 * a * (z_plane - p[:, 2])
    return (v[:, 2] + np.sqrt(np.maximum(disc, 0.0))) / (2 * a)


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
    noise = noise or HopNoise()
    if not 0.0 < mcc_at_frac < 1.0:
        raise ConfigError("mcc_at_frac", mcc_at_frac, "must be between 0 and 1 (exclusive)")
    K = len(plan.start)
    fuel = _fuel(fuel_kg, K, robot)
    ok = plan.feasible
    v0p = np.where(ok[:, None], plan.v0_vec, 0.0)
    tp = np.where(ok, plan.t_flight_s, 0.0)
    v_act = _perturb(v0p, rng, noise.speed_frac, noise.pointing_rad, 0.0)
    z_t = plan.target[:, 2]
    mcc_noise = rng.standard_normal((K, 4))  # drawn always: same stream with or without MCC
    if mid_course:
        tc = mcc_at_frac * tp
        pc = plan.start + v_act * tc[:, None]
        pc[:, 2] -= 0.5 * g * tc**2
        vc = v_act.copy()
        vc[:, 2] -= g * tc
        T = np.maximum(tp - tc, 1e-9)
        v_req = (plan.target - pc) / T[:, None]
        v_req[:, 2] += 0.5 * g * T
        dv_c = v_req - vc
        dv_mcc = np.linalg.norm(dv_c, axis=1)
        sig = noise.mcc_frac * dv_mcc + noise.mcc_floor_mps
        v_new = v_req + mcc_noise[:, :3] * (sig / np.sqrt(3.0))[:, None]
        t2 = _land_on_plane(pc, v_new, z_t, g)
        land = pc + v_new * t2[:, None]
        land[:, 2] -= 0.5 * g * t2**2
        v_end = v_new.copy()
        v_end[:, 2] -= g * t2
        t_total = tc + t2
    else:
        dv_mcc = np.zeros(K)
        t1 = _land_on_plane(plan.start, v_act, z_t, g)
        land = plan.start + v_act * t1[:, None]
        land[:, 2] -= 0.5 * g * t1**2
        v_end = v_act.copy()
        v_end[:, 2] -= g * t1
        t_total = t1
    v_land = np.linalg.norm(v_end, axis=1)
    dv_brake, impact = _brake(v_land, cfg)
    dv_launch = np.linalg.norm(v_act, axis=1)
    dv_total = dv_launch + dv_mcc + dv_brake
    prop = propellant_for_delta_v_kg(robot.isp_s, robot.dry_mass_kg + fuel, dv_total)

    def m(a):
        return np.where(ok, a, np.nan) if a.ndim == 1 else np.where(ok[:, None], a, np.nan)

    return HopOutcome(
        landing=m(land),
        miss_m=m(np.hypot(*(land - plan.target)[:, :2].T)),
        t_flight_s=m(t_total),
        landing_speed_mps=m(v_land),
        dv_launch_mps=m(dv_launch),
        dv_mcc_mps=m(dv_mcc),
        dv_brake_mps=m(dv_brake),
        dv_total_mps=m(dv_total),
        propellant_kg=m(prop),
        hard_landing=ok & (impact > cfg.max_safe_impact_mps),
    )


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
