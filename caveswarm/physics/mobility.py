"""How a SphereX robot gets from one resting place to the next: its mobility mode.

The paper's discussion names "hopping, short flights and rolling". Three modes, each a
physical model with its assumptions in docs/model/physics.md ("Mobility modes"):

- ``propulsive`` (the default): a ballistic hop with a braking burn that cancels the whole
  landing speed (`physics.hop_planner`, unchanged).
- ``passive``: the same hop, but the braking burn only takes off what the landing speed has
  above the safe impact speed (A8: 2 m/s); a hop that lands slower needs no burn at all. The
  robot stops where it lands (A15: the impact's energy is absorbed by the shell).
- ``bounce``: a passive landing on which the robot bounces and rolls on. It aims short of the
  target, at the point from which its bounces and roll-out end at the target. Impact: normal
  restitution e_n (A16: 0.3), the ball leaves rolling without slip, so its horizontal speed
  becomes v_t / (1 + k), k = I / (m r^2) (angular momentum about the contact point is
  conserved; sliding friction reaches the same rolling speed, whatever its coefficient). The
  bounces (normal speed e_n^j v_n, flight 2 e_n^j v_n / g each) carry it 2 e_n v_n v_roll /
  (g (1 - e_n)); then it rolls against a rolling resistance c_rr (A17: 0.15) over the real floor
  profile until its kinetic energy (1 + k) v^2 / 2 per unit mass is spent on c_rr g s + g dz.
  A rise steeper than a step of r / 2 between floor samples (a boulder face, a wall) stops it.

Everything is batched over K moves. `Mobility.plan` and `Mobility.execute` take and return what
`plan_hops` and `execute_hops` do, so the world calls whichever the scenario chose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.ballistics import arc_points, arc_vz_mps, min_speed_arc
from caveswarm.physics.body import SphereX
from caveswarm.physics.hop_flight import HopNoise, HopOutcome, execute_hops
from caveswarm.physics.hop_plan import HopConfig, HopPlan, rest_position
from caveswarm.physics.hop_planner import plan_hops

__all__ = [
    "MOBILITY",
    "Mobility",
    "bounce_flat",
    "get_mobility",
    "roll_on_floor",
    "rolling_ratio",
]

#: A8: the impact speed a SphereX shell survives (m/s); `HopConfig.max_safe_impact_mps`.
SAFE_IMPACT_MPS = HopConfig().max_safe_impact_mps
#: A16: normal coefficient of restitution of the shell on basalt (ASSUMPTION; the paper gives
#: none; 0.3 is a damped shell, between a dropped rock's 0.1-0.2 and a rubber ball's 0.8).
RESTITUTION = 0.3
#: A17: rolling resistance coefficient of a 0.3 m sphere on a lava-tube floor (ASSUMPTION: the
#: 0.1-0.3 range measured for rover wheels on regolith and gravel; 0.15).
ROLLING_RESISTANCE = 0.15
#: Floor samples along a roll-out (m), and the step between two of them that stops a roll.
_ROLL_STEP_M = 0.1
_STEP_FRAC_OF_R = 0.5
#: An aim point is used only if the real roll-out ends this close to the target (m, and at
#: most this fraction of the move); else the move is a plain passive hop to the target.
_AIM_TOL_M = 0.5
_AIM_TOL_FRAC = 0.1
_BISECT_STEPS = 40


def rolling_ratio(robot: SphereX) -> float:
    """k = I / (m r^2) of the robot at wet mass (0.178 for Table 1's 3 kg, 0.15 m, 0.012 kg m^2;
    a uniform ball has 0.4, a thin shell 2/3)."""
    return robot.inertia_kg_m2 / (robot.wet_mass_kg * robot.radius_m**2)


def bounce_flat(v_t, v_n, g, k, e_n=RESTITUTION, c_rr=ROLLING_RESISTANCE, slope=0.0):
    """Bounces and roll-out on a plane of constant ``slope`` (rise over run along the motion)
    after an impact at horizontal speed ``v_t`` and normal (downward) speed ``v_n`` (m/s).

    Returns (distance m, time s, rolling speed m/s, inf distance where the slope is too steep
    for the resistance to stop it). Closed forms (module doc): v_roll = v_t / (1 + k);
    bounces 2 e_n v_n / (g (1 - e_n)) s long; roll (1 + k) v_roll^2 / (2 g (c_rr cos a + sin a))
    m in 2 s / v_roll s (uniform deceleration). Broadcasts."""
    v_t, v_n = np.asarray(v_t, float), np.asarray(v_n, float)
    v_roll = v_t / (1.0 + k)
    t_b = 2.0 * e_n * v_n / (g * (1.0 - e_n))
    a = np.arctan(np.asarray(slope, float))
    resist = c_rr * np.cos(a) + np.sin(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_roll = np.where(resist > 0.0, (1.0 + k) * v_roll**2 / (2.0 * g * resist), np.inf)
        t_roll = np.where(v_roll > 0.0, 2.0 * s_roll / v_roll, 0.0)
    return v_roll * t_b + s_roll, t_b + t_roll, v_roll


@dataclass(frozen=True)
class RollOut:
    """Where K roll-outs stop: distance along the direction (m), rest points (K,3), time (s),
    and the speed (m/s) at which a roll stopped by rock hit it (0 where it rolled to rest)."""

    distance_m: np.ndarray
    rest: np.ndarray
    t_s: np.ndarray
    hit_speed_mps: np.ndarray


def roll_on_floor(
    cave,
    p0,
    direction,
    v_t,
    v_n,
    g,
    robot: SphereX,
    e_n=RESTITUTION,
    c_rr=ROLLING_RESISTANCE,
    max_m: float = 40.0,
) -> RollOut:
    """Bounce and roll K robots over the real floor from landing points ``p0`` (K,3) along
    horizontal unit ``direction`` (K,2), after an impact at ``v_t``, ``v_n`` (K,) (m/s).

    The floor is sampled every 0.1 m (`cave.floor_z`, boulders included). The bounces are
    flights over it (only a missing floor stops them); from where they end the energy per unit
    mass E(s) = (1 + k) v_roll^2 / 2 - g (c_rr (s - s_b) + z(s) - z(s_b)) decides where the
    roll stops (linear in the last sample gap); a missing floor or a rise of more than r / 2
    between samples stops it at the last sample before, at the speed it then has."""
    k = rolling_ratio(robot)
    r = robot.radius_m
    K = len(p0)
    v_roll = np.asarray(v_t, float) / (1.0 + k)
    t_b = 2.0 * e_n * np.asarray(v_n, float) / (g * (1.0 - e_n))
    s_b = v_roll * t_b  # the bounces' part
    e0 = 0.5 * (1.0 + k) * v_roll**2
    reach = float(np.nanmax(s_b + 2.0 * e0 / (g * c_rr), initial=0.0)) + 2 * _ROLL_STEP_M
    n = int(min(np.ceil(min(reach, max_m) / _ROLL_STEP_M), max_m / _ROLL_STEP_M)) + 2
    s = np.arange(n) * _ROLL_STEP_M  # (n,)
    xy = p0[:, None, :2] + direction[:, None, :] * s[None, :, None]
    z = np.asarray(cave.floor_z(xy.reshape(-1, 2)), float).reshape(K, n)
    rolling = s[None, :] >= s_b[:, None]
    j_b = np.argmax(rolling | (s[None, :] >= s[-1]), axis=1)  # first sample of the roll
    z_b = z[np.arange(K), j_b]
    energy = e0[:, None] - g * (c_rr * (s[None, :] - s_b[:, None]) + z - z_b[:, None])
    energy = np.where(rolling, energy, e0[:, None])
    rock = ~np.isfinite(z)
    rock[:, 1:] |= rolling[:, 1:] & (np.diff(z, axis=1) > _STEP_FRAC_OF_R * r)
    stop_e = (energy <= 0.0) & rolling
    stop_e[:, 0] |= e0 <= 0.0
    first_e = np.where(stop_e.any(axis=1), np.argmax(stop_e, axis=1), n)
    first_rock = np.where(rock.any(axis=1), np.argmax(rock, axis=1), n)
    rows = np.arange(K)
    by_energy = first_e <= first_rock
    dist = np.empty(K)
    hit = np.zeros(K)
    # Energy ran out between samples j-1 and j: linear in E over the gap.
    je = np.clip(first_e, 1, n - 1)
    e_prev, e_here = energy[rows, je - 1], energy[rows, je]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip(e_prev / (e_prev - e_here), 0.0, 1.0)
    dist[by_energy] = np.where(e0 <= 0.0, 0.0, s[je - 1] + frac * _ROLL_STEP_M)[by_energy]
    jr = np.clip(first_rock - 1, 0, n - 1)
    dist[~by_energy] = s[jr][~by_energy]
    e_hit = np.maximum(energy[rows, jr], 0.0)
    hit[~by_energy] = np.sqrt(2.0 * e_hit / (1.0 + k))[~by_energy]
    # Time: bounces, then the roll at v(s) = sqrt(2 E / (1 + k)), exact per gap for E linear.
    v = np.sqrt(np.maximum(2.0 * energy / (1.0 + k), 0.0))
    gap = np.clip(
        np.minimum(dist[:, None], s[None, 1:]) - np.maximum(s_b[:, None], s[None, :-1]), 0.0, None
    )
    v_end = np.where(s[None, 1:] <= dist[:, None], v[:, 1:], 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(gap > 0.0, 2.0 * gap / (v[:, :-1] + v_end), 0.0)
    t = t_b + dt.sum(axis=1)
    end_xy = p0[:, :2] + direction * dist[:, None]
    rest = rest_position(cave, end_xy, r)
    bad = ~np.isfinite(rest[:, 2])
    rest[bad] = p0[bad]
    return RollOut(dist, rest, t, hit)


@dataclass(frozen=True)
class Mobility:
    """A mobility mode: the hop settings it flies with and whether it bounces and rolls on."""

    name: str
    hop_config: HopConfig
    rolls: bool = False
    restitution: float = RESTITUTION
    rolling_resistance: float = ROLLING_RESISTANCE

    def plan(
        self,
        cave,
        start,
        target,
        fuel_kg=None,
        robot: SphereX | None = None,
        g: float | None = None,
        config: HopConfig | None = None,
    ) -> HopPlan:
        """`plan_hops` for this mode. A bouncing move's plan keeps ``target`` (where the robot
        comes to rest) and the arc to its aim point (``v0_vec``, ``t_flight_s``: the flight
        alone); moves whose roll-out cannot be made to end at the target are plain passive
        hops to it."""
        cfg = config or self.hop_config
        direct = plan_hops(cave, start, target, fuel_kg=fuel_kg, robot=robot, g=g, config=cfg)
        if not self.rolls or len(direct.start) == 0:
            return direct
        return self._plan_bounce(cave, direct, fuel_kg, robot or SphereX(), float(g), cfg)

    def _plan_bounce(
        self, cave, direct: HopPlan, fuel_kg, robot: SphereX, g: float, cfg: HopConfig
    ) -> HopPlan:
        start, target = direct.start, direct.target
        d = target - start
        D = np.hypot(d[:, 0], d[:, 1])
        try_ = D > 2 * _ROLL_STEP_M
        if not try_.any():
            return direct
        idx = np.flatnonzero(try_)
        a, Dk = start[idx], D[idx]
        u = d[idx, :2] / Dk[:, None]
        slope = d[idx, 2] / Dk
        # The apex cap under the lowest ceiling over the line (the planner's first guess).
        line = a[:, None, :2] + d[idx, None, :2] * np.linspace(0.0, 1.0, 5)[None, :, None]
        ceil = np.asarray(cave.ceiling_z(line.reshape(-1, 2)), float).reshape(len(idx), -1)
        cap = (
            np.nanmin(ceil, axis=1)
            - robot.radius_m
            - cfg.margin_m
            - cfg.ceiling_allowance_m
            - a[:, 2]
        )
        k = rolling_ratio(robot)
        # Bisection on the aim range R: R + roll-out(R) = D on a plane of the move's slope.
        lo, hi = np.zeros(len(idx)), Dk.copy()
        for _ in range(_BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            reach = mid + self._reach_flat(mid, slope * mid, cap, g, k, slope, cfg)
            short = reach < Dk
            lo = np.where(short, mid, lo)
            hi = np.where(short, hi, mid)
        aim = rest_position(cave, a[:, :2] + u * lo[:, None], robot.radius_m)
        ok = np.isfinite(aim[:, 2]) & (lo > 1e-3)
        if not ok.any():
            return direct
        sel = idx[ok]
        fuel = (
            None
            if fuel_kg is None
            else np.broadcast_to(np.asarray(fuel_kg, float), (len(start),))[sel]
        )
        arc = plan_hops(cave, start[sel], aim[ok], fuel_kg=fuel, robot=robot, g=g, config=cfg)
        # The real roll-out from the planned arc's landing (braked to the safe speed).
        v_land = np.nan_to_num(_landing_velocity(arc, g))  # refused arcs (NaN): not chosen
        vt, vn = _impact(v_land, cfg)
        roll = roll_on_floor(
            cave, aim[ok], u[ok], vt, vn, g, robot, self.restitution, self.rolling_resistance
        )
        miss = np.hypot(*(roll.rest[:, :2] - target[sel, :2]).T)
        good = (
            arc.feasible
            & (miss <= np.minimum(_AIM_TOL_M, _AIM_TOL_FRAC * D[sel]))
            & (roll.hit_speed_mps <= cfg.max_safe_impact_mps)
            & ~(arc.propellant_kg > direct.propellant_kg[sel])
        )
        if not good.any():
            return direct
        rows = sel[good]
        out = direct.packed()
        new = arc.packed()[good]
        new[:, 3:6] = target[rows]  # the plan names where the robot comes to rest
        out[rows] = new
        return HopPlan.unpacked(out)

    def _reach_flat(self, R, dz, cap, g, k, slope, cfg):
        """Bounce and roll-out distance after the cheapest arc of range R (closed form)."""
        vx, vz, t, _, feasible = min_speed_arc(R, dz, cap, g)
        v_land = np.stack([vx, np.zeros_like(vx), arc_vz_mps(vz, t, g)], axis=1)
        vt, vn = _impact(v_land, cfg)
        s, _, _ = bounce_flat(vt, vn, g, k, self.restitution, self.rolling_resistance, slope)
        return np.where(feasible & np.isfinite(s), s, 0.0)

    def execute(
        self,
        plan: HopPlan,
        rng: np.random.Generator,
        g: float,
        fuel_kg: ArrayLike | None = None,
        robot: SphereX | None = None,
        noise: HopNoise | None = None,
        mid_course: bool = False,
        mcc_at_frac: float = 0.5,
        config: HopConfig | None = None,
        cave=None,
    ) -> HopOutcome:
        """`execute_hops` for this mode: a bouncing move flies its arc to the aim point (with
        the same launch errors and correction), then bounces and rolls on from where it
        actually lands, at the speed it actually has, along its actual heading."""
        cfg = config or self.hop_config
        kw = dict(
            fuel_kg=fuel_kg,
            robot=robot,
            noise=noise,
            mid_course=mid_course,
            mcc_at_frac=mcc_at_frac,
            config=cfg,
        )
        if not self.rolls:
            return execute_hops(plan, rng, g, **kw)
        if cave is None:
            raise ConfigError("execute.cave", None, "a bouncing mobility needs the cave")
        robot = robot or SphereX()
        t = plan.t_flight_s
        aim = arc_points(plan.start, plan.v0_vec, t, g, 1, frac=np.ones(1))[:, 0]
        far = np.hypot(*(aim[:, :2] - plan.target[:, :2]).T)
        rolls = plan.feasible & (far > 1e-6)
        flown = replace(plan, target=np.where(rolls[:, None], aim, plan.target))
        out = execute_hops(flown, rng, g, **kw)
        if not rolls.any():
            return out
        r = np.flatnonzero(rolls)
        v = out.landing_velocity[r]
        heading = v[:, :2] / np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-12)[:, None]
        vt, vn = _impact(v, cfg)
        roll = roll_on_floor(
            cave,
            out.landing[r],
            heading,
            vt,
            vn,
            g,
            robot,
            self.restitution,
            self.rolling_resistance,
        )
        landing = out.landing.copy()
        landing[r] = roll.rest
        t_s = out.t_flight_s.copy()
        t_s[r] += roll.t_s
        miss = out.miss_m.copy()
        miss[r] = np.hypot(*(roll.rest[:, :2] - plan.target[r, :2]).T)
        hard = out.hard_landing.copy()
        hard[r] |= roll.hit_speed_mps > cfg.max_safe_impact_mps
        return replace(out, landing=landing, t_flight_s=t_s, miss_m=miss, hard_landing=hard)


def _landing_velocity(plan: HopPlan, g: float) -> np.ndarray:
    """Velocity (K,3) (m/s) at the end of each planned arc: v0 - g t z_hat."""
    v = plan.v0_vec.copy()
    v[:, 2] = arc_vz_mps(v[:, 2], plan.t_flight_s, g)
    return v


def _impact(v_land: np.ndarray, cfg: HopConfig) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal and downward speed (m/s) at impact after the braking burn of a passive-mode
    landing: the burn (along -v) takes the speed down to the touchdown speed if it is above."""
    speed = np.linalg.norm(v_land, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(speed > cfg.touchdown_speed_mps, cfg.touchdown_speed_mps / speed, 1.0)
    return np.hypot(v_land[:, 0], v_land[:, 1]) * scale, np.maximum(-v_land[:, 2], 0.0) * scale


# A passive landing brakes only what exceeds the safe impact speed (A8).
_SOFT = HopConfig(touchdown_speed_mps=SAFE_IMPACT_MPS)

MOBILITY: dict[str, Mobility] = {
    "propulsive": Mobility("propulsive", HopConfig()),
    "passive": Mobility("passive", _SOFT),
    "bounce": Mobility("bounce", _SOFT, rolls=True),
}


def get_mobility(name: str) -> Mobility:
    """The mobility mode of that name (`team.mobility` in a scenario)."""
    if name not in MOBILITY:
        raise ConfigError("team.mobility", name, f"must be one of {', '.join(MOBILITY)}")
    return MOBILITY[name]
