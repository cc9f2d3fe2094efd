"""The analytic Table 4 models as a sweep run function: microseconds per run, no simulation.

`table4_model(scenario)` answers the paper's question for one scenario from its equations
(`caveswarm.mapping.feasibility`): robots needed (eq. 7), camera range (eq. 6), hops (eq. 8) and
the map time of the paper's fit and of eq. 9 read literally. Sweep it to compare against the
simulation (``run = "caveswarm.sweep.analytic:table4_model"``), or as a cheap real run function
for testing and measuring the sweep machinery itself.
"""

from __future__ import annotations

import math

import numpy as np

from caveswarm.config import Scenario
from caveswarm.mapping.feasibility import MODELS as MAP_TIME_MODELS
from caveswarm.mapping.feasibility import MissionSetup, hops_eq8, robots_needed
from caveswarm.physics.body import gravity_mps2


def table4_model(scenario: Scenario) -> dict[str, float | int | str]:
    """Metrics of the analytic model for a straight tube with the scenario's size and radio.

    time_s, map_time_s: the paper-fit map time (s); eq9_time_s: eq. 9 as printed (s);
    robots: eq. 7 (or the scenario's fixed team size); range_m: camera range at the
    resolution (m); hops: eq. 8; panoramas: imaging stops 2R apart over the cave (eq. 8's
    second term, rounded up).
    """
    spec = scenario.cave.spec()
    setup = MissionSetup(
        link_range_m=scenario.radio.range_m,
        tube_height_m=spec.height_m,
        tube_width_m=spec.width_m,
        g_m_s2=gravity_mps2(spec.body),
    )
    d = np.asarray(spec.length_m)
    res = np.asarray(scenario.mission.resolution_mm2_per_px)
    range_m = float(setup.camera.range_m(res))
    n = scenario.team.n_robots
    robots = int(robots_needed(d, setup.link_range_m)) if n == "auto" else int(n)
    time_s = 60.0 * float(MAP_TIME_MODELS["paper_fit"].map_time_min(d, res, setup))
    return {
        "time_s": time_s,
        "map_time_s": time_s,
        "eq9_time_s": 60.0 * float(MAP_TIME_MODELS["eq9_literal"].map_time_min(d, res, setup)),
        "robots": robots,
        "range_m": range_m,
        "hops": float(hops_eq8(d, range_m, setup.link_range_m)),
        "panoramas": math.ceil(spec.length_m / (2.0 * range_m)),
        "delivered_fraction": 1.0,
        "outcome": "analytic",
    }
