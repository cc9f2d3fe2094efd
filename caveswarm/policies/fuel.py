"""What a move will cost: closed-form propellant estimates a team uses to plan its roles.

The world charges every hop exactly (the mesh-checked planner and the rocket equation); a
policy deciding where to send whom needs a figure before it asks. Here a route of length d is
flown as ceil(d / leg) equal hops, each the minimum-speed arc under the cave's ceiling
(`physics.ballistics.ballistic_min_dv`) with a braking burn that cancels the landing speed (on level
ground, equal to the launch speed), and the summed delta-v is turned into propellant by the
rocket equation (`physics.rocket`). Routes are measured along the passages (through the
junction between passages). The estimate leaves out landing errors, mid-course corrections,
grade and lateral steps; callers multiply it by a safety factor.
"""

from __future__ import annotations

import numpy as np

from caveswarm.physics.ballistics import ballistic_min_dv
from caveswarm.physics.rocket import propellant_for_delta_v_kg

# Headroom the planner keeps under the roof (m): its margin and faceting allowance
# (HopConfig.margin_m + ceiling_allowance_m); the arched roof is lower off the centreline,
# hence the 0.85 of the nominal height.
_ROOF_MARGIN_M = 0.13
_ROOF_FRACTION = 0.85


class FuelModel:
    """Propellant estimates (kg) for one world's robot, gravity and cave."""

    def __init__(self, world, leg_m: float = 30.0):
        self.world = world
        self.leg_m = float(leg_m)
        spec, r = world.cave.spec, world.robot.radius_m
        self.max_apex_m = max(_ROOF_FRACTION * spec.height_m - 2.0 * r - _ROOF_MARGIN_M, 0.3)

    def hop_dv_mps(self, length_m: np.ndarray | float) -> np.ndarray:
        """Launch plus braking delta-v (m/s) of one level hop of `length_m` under the roof."""
        arc = ballistic_min_dv(np.maximum(length_m, 0.0), 0.0, self.max_apex_m, self.world.g)
        return 2.0 * np.nan_to_num(arc["v0"], nan=np.inf)

    def route_kg(self, dist_m: np.ndarray | float, fuel_kg: np.ndarray | float) -> np.ndarray:
        """Propellant (kg) to fly `dist_m` along the passages in hops of at most `leg_m`,
        starting with `fuel_kg` on board (a lighter robot needs less)."""
        d = np.asarray(dist_m, np.float64)
        legs = np.maximum(np.ceil(d / self.leg_m - 1e-9), 1.0)
        dv = np.where(d > 0.05, legs * self.hop_dv_mps(d / legs), 0.0)
        robot = self.world.robot
        m0 = robot.dry_mass_kg + np.asarray(fuel_kg, np.float64)
        return propellant_for_delta_v_kg(robot.isp_s, m0, dv)

    def path_m(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance (m) along the passages between points a (N, 3) and b (N, 3)."""
        cave = self.world.cave
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        sa, oa, pa = cave.locate(a)
        sb, ob, pb = cave.locate(b)
        same = np.hypot(sa - sb, oa - ob)
        out = np.where(pa == pb, same, np.linalg.norm(a - b, axis=1))
        for j in np.flatnonzero(pa != pb):
            out[j] = self._via_junctions(
                int(pa[j]), float(sa[j]), int(pb[j]), float(sb[j]), float(out[j])
            )
        return out

    def _via_junctions(self, p: int, s: float, q: int, t: float, straight: float) -> float:
        """Along the passages from (p, s) to (q, t) when one is a branch of the other (the
        straight line, lengthened by a fifth, for deeper trees)."""
        passages = self.world.cave.passages
        if passages[q].parent == p:
            return abs(s - passages[q].junction_station_m) + max(t, 0.0)
        if passages[p].parent == q:
            return max(s, 0.0) + abs(t - passages[p].junction_station_m)
        pp, qp = passages[p].parent, passages[q].parent
        if pp is not None and pp == qp:
            return (
                max(s, 0.0)
                + abs(passages[p].junction_station_m - passages[q].junction_station_m)
                + max(t, 0.0)
            )
        return 1.2 * straight

    def trip_kg(self, a: np.ndarray, b: np.ndarray, fuel_kg: float) -> float:
        """Propellant (kg) of one trip from point a to point b."""
        return float(self.route_kg(self.path_m(a[None], b[None])[0], fuel_kg))
