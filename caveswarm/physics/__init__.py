"""SphereX hopper physics: gravity, mass budget, propellants, rocket equation, hops, attitude.

Plain functions over numpy arrays of robots (structure of arrays). Knows the `Cave` (for
mesh-checked hops) but nothing of the world simulation above it.
"""

from caveswarm.physics.ballistics import ballistic_min_dv
from caveswarm.physics.body import (
    G0_MPS2,
    GRAVITY_MPS2,
    MassBudget,
    SphereX,
    gravity_mps2,
)
from caveswarm.physics.hop_flight import HopNoise, HopOutcome, execute_hops
from caveswarm.physics.hop_plan import (
    HopConfig,
    HopPlan,
    Infeasible,
    plan_hops_analytic,
    rest_position,
)
from caveswarm.physics.hop_planner import plan_hops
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
from caveswarm.physics.skylight import skylight_ascent, skylight_descent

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
