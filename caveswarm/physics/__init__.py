"""SphereX hopper physics: gravity, mass budget, propellants, rocket equation, hops, attitude.

Plain functions over numpy arrays of robots (structure of arrays). Knows the `Cave` (for
mesh-checked hops) but nothing of the world simulation above it.
"""

from caveswarm.physics.body import (
    G0_MPS2,
    GRAVITY_MPS2,
    MassBudget,
    SphereX,
    gravity_mps2,
)
from caveswarm.physics.hop import (
    HopConfig,
    HopNoise,
    HopOutcome,
    HopPlan,
    Infeasible,
    ballistic_min_dv,
    execute_hops,
    plan_hops,
    plan_hops_analytic,
    rest_position,
    skylight_ascent,
    skylight_descent,
)
from caveswarm.physics.propellants import (
    DEFAULT_PROPELLANT,
    Propellant,
    get_propellant,
    load_propellants,
)
from caveswarm.physics.rocket import (
    delta_v_mps,
    hover_time_s,
    propellant_for_delta_v_kg,
    propellant_for_hover_kg,
)

__all__ = [
    "DEFAULT_PROPELLANT",
    "G0_MPS2",
    "GRAVITY_MPS2",
    "HopConfig",
    "HopNoise",
    "HopOutcome",
    "HopPlan",
    "Infeasible",
    "MassBudget",
    "Propellant",
    "SphereX",
    "ballistic_min_dv",
    "delta_v_mps",
    "execute_hops",
    "get_propellant",
    "gravity_mps2",
    "hover_time_s",
    "load_propellants",
    "plan_hops",
    "plan_hops_analytic",
    "propellant_for_delta_v_kg",
    "propellant_for_hover_kg",
    "rest_position",
    "skylight_ascent",
    "skylight_descent",
]
