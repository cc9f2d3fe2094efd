"""Local navigation: Rimon-Koditschek navigation functions on sphere worlds (paper Figure 8)."""

from caveswarm.navigation.navfunc import (
    FIG8_CENTRES,
    FIG8_GOAL,
    FIG8_RADII,
    FIG8_START,
    SphereWorld,
    boulder_hop_targets,
    fig8_world,
    gradient_flow,
    navfunc,
    navfunc_grad,
    path_clearance,
)

__all__ = [
    "FIG8_CENTRES",
    "FIG8_GOAL",
    "FIG8_RADII",
    "FIG8_START",
    "SphereWorld",
    "boulder_hop_targets",
    "fig8_world",
    "gradient_flow",
    "navfunc",
    "navfunc_grad",
    "path_clearance",
]
