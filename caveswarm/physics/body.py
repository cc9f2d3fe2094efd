"""Gravity presets and the SphereX robot: Table 1 mass budget, size, thrust, propellant load.

Sources: the SphereX paper (Kalita et al.), Table 1 and system overview; FACTS.md for the
0.30 m diameter. Assumptions not stated in the paper are marked ASSUMPTION and listed in
docs/model/physics.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

from caveswarm.errors import ConfigError

#: Standard gravity used to turn Isp (s) into exhaust velocity (m/s): v_e = Isp * g0.
G0_MPS2 = 9.80665

#: Surface gravity presets (m/s^2). Mars value as used in the paper.
GRAVITY_MPS2: dict[str, float] = {"mars": 3.711, "moon": 1.62, "earth": 9.80665}


def gravity_mps2(body: str | float) -> float:
    """Surface gravity (m/s^2) of a named body ("mars", "moon", "earth") or a custom value.

    A number is taken as a custom gravity and must be positive and finite.
    """
    if isinstance(body, str):
        key = body.strip().lower()
        if key not in GRAVITY_MPS2:
            raise ConfigError("body", body, f"must be one of {sorted(GRAVITY_MPS2)} or a number")
        return GRAVITY_MPS2[key]
    g = float(body)
    if not math.isfinite(g) or g <= 0.0:
        raise ConfigError("gravity_mps2", body, "must be a finite number > 0")
    return g


@dataclass(frozen=True)
class MassBudget:
    """SphereX mass budget, Table 1 of the paper (kg). Every item can be overridden.

    ``propulsion_kg`` is the whole propulsion subsystem (tanks, thrusters, valves AND the
    propellant they hold). ``propulsion_hardware_kg`` is the part that is not propellant
    (ASSUMPTION: 0.3 kg, the paper gives no split), so at most 0.5 kg of propellant fits.
    """

    electronics_kg: float = 0.2
    power_kg: float = 0.3
    camera_kg: float = 0.3  # stereo camera + laser rangefinder
    propulsion_kg: float = 0.8
    adcs_kg: float = 0.4  # 3 reaction wheels
    payload_kg: float = 1.0  # science payload
    propulsion_hardware_kg: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "electronics_kg",
            "power_kg",
            "camera_kg",
            "propulsion_kg",
            "adcs_kg",
            "payload_kg",
            "propulsion_hardware_kg",
        ):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0.0:
                raise ConfigError(f"mass_budget.{name}", v, "must be a finite number >= 0")
        if self.propulsion_hardware_kg > self.propulsion_kg:
            raise ConfigError(
                "mass_budget.propulsion_hardware_kg",
                self.propulsion_hardware_kg,
                f"must be <= propulsion_kg = {self.propulsion_kg}",
            )

    @property
    def total_kg(self) -> float:
        """Wet mass with the propulsion subsystem full (Table 1 sums to 3.0 kg)."""
        return (
            self.electronics_kg
            + self.power_kg
            + self.camera_kg
            + self.propulsion_kg
            + self.adcs_kg
            + self.payload_kg
        )

    @property
    def max_propellant_kg(self) -> float:
        """Largest propellant load the propulsion budget holds."""
        return self.propulsion_kg - self.propulsion_hardware_kg


@dataclass(frozen=True)
class SphereX:
    """One SphereX robot type (all robots of a team share it; their fuel is a per-robot array).

    - ``propellant_kg``: load at the start (ASSUMPTION default: the full 0.5 kg the budget holds).
    - ``dry_mass_kg`` = Table 1 total minus the propellant capacity; a robot carrying less than
      the full load is lighter by the difference.
    - ``thrust_n``: total of the 4 thrusters (ASSUMPTION 40 N, thrust/weight 3.6 on Mars, 1.36 on
      Earth; the paper gives none).
    - ``inertia_kg_m2``: about any axis (FACTS.md: 0.012 kg m^2, the value the eq. 4 gains use).
    """

    budget: MassBudget = field(default_factory=MassBudget)
    radius_m: float = 0.15
    propellant_kg: float = 0.5
    propellant: str = "kerosene/H2O2"
    thrust_n: float = 40.0
    inertia_kg_m2: float = 0.012

    def __post_init__(self) -> None:
        if not math.isfinite(self.radius_m) or self.radius_m <= 0.0:
            raise ConfigError("robot.radius_m", self.radius_m, "must be a finite number > 0")
        cap = self.budget.max_propellant_kg
        if not math.isfinite(self.propellant_kg) or not 0.0 <= self.propellant_kg <= cap + 1e-12:
            raise ConfigError(
                "robot.propellant_kg",
                self.propellant_kg,
                f"must be between 0 and {cap:g} kg (propulsion_kg {self.budget.propulsion_kg:g}"
                f" minus propulsion_hardware_kg {self.budget.propulsion_hardware_kg:g})",
            )
        if not math.isfinite(self.thrust_n) or self.thrust_n <= 0.0:
            raise ConfigError("robot.thrust_n", self.thrust_n, "must be a finite number > 0")
        if not math.isfinite(self.inertia_kg_m2) or self.inertia_kg_m2 <= 0.0:
            raise ConfigError(
                "robot.inertia_kg_m2", self.inertia_kg_m2, "must be a finite number > 0"
            )
        # Validates the name early so a typo fails at configuration, not mid-run.
        from caveswarm.physics.propellants import get_propellant

        get_propellant(self.propellant)

    @property
    def dry_mass_kg(self) -> float:
        """Mass with empty tanks (kg)."""
        return self.budget.total_kg - self.budget.max_propellant_kg

    @property
    def wet_mass_kg(self) -> float:
        """Mass at the start with ``propellant_kg`` loaded (kg)."""
        return self.dry_mass_kg + self.propellant_kg

    @cached_property  # the planner reads it on every call; the catalogue lookup is a scan
    def isp_s(self) -> float:
        """Specific impulse (s) of the configured propellant (Tables 2/3)."""
        from caveswarm.physics.propellants import get_propellant

        return get_propellant(self.propellant).isp_s

    @property
    def exhaust_velocity_mps(self) -> float:
        """Effective exhaust velocity v_e = Isp g0 (m/s)."""
        return self.isp_s * G0_MPS2

    def with_(self, **changes: object) -> SphereX:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)
