"""The stop planner never sends a mapper back to a stop it could not reach."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.missions import make_policy
from caveswarm.policies.moves import StopPlanner
from caveswarm.sim.run import run_world
from caveswarm.sim.world import World


def test_a_stop_given_up_is_never_offered_again():
    w = World(
        Scenario.load("paper_250m").with_overrides(
            {"cave.length_m": 60.0, "team.n_robots": 4, "mission.resolution_mm2_per_px": 20.0}
        )
    )
    plan = StopPlanner(w)
    first = plan.next_stop()[1]
    seen = [first]
    for _ in range(5):
        plan.give_up_stop()
        nxt = plan.next_stop()
        assert nxt is not None
        assert all(np.linalg.norm(nxt[1] - p) > 1e-9 for p in seen)
        seen.append(nxt[1])


@pytest.mark.slow
def test_bucket_brigade_does_not_idle_in_the_terrestrial_tube():
    """earth_analogue under the paper's operation spent its week on the clock: a mapper whose
    stop could not be reached (its travel refused as blocked) gave up only the faces seen from
    where it stood, so the same stop came back as the best one for the next face, and the
    mapper asked for it every 10 s while the rest of the team held."""
    sc = Scenario.load("earth_analogue").with_overrides(
        {
            "cave.length_m": 300.0,
            "mission.time_limit_s": 6 * 3600.0,
            "team.propellant_kg": 0.5,
            "team.budget": {},
            "mission.policy": "bucket_brigade",
        }
    )
    w = run_world(World(sc), make_policy("bucket_brigade"))
    assert w.outcome != "time_limit"
    refused = [e.robot for e in w.log.select(outcome="refused")]
    assert max(refused.count(r) for r in set(refused)) < 100
