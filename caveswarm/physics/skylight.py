"""Skylight shafts: the cost of descending into a lava tube through its skylight and of climbing
back out, rest to rest (time, delta-v, propellant by the rocket equation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from caveswarm.errors import ConfigError
from caveswarm.physics.body import SphereX
from caveswarm.physics.rocket import propellant_for_delta_v_kg

__all__ = ["skylight_ascent", "skylight_descent"]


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
