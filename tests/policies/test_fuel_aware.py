"""The fuel-aware team: the whole team's propellant goes into imaging, nobody runs dry where it
cuts the radio path, and a failed relay's slot is held again."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.missions import make_policy
from caveswarm.policies import POLICIES, FuelAwareTeam
from caveswarm.policies.fuel import FuelModel
from caveswarm.policies.fuel_aware import HOLDING, NEAR_SLOT_M
from caveswarm.sim.diagnosis import diagnose
from caveswarm.sim.run import run_world
from caveswarm.sim.world import FAILED, World


def scenario(**overrides) -> Scenario:
    base = {"cave.length_m": 120.0, "team.n_robots": 6, "mission.resolution_mm2_per_px": 30.0}
    return Scenario.load("paper_250m").with_overrides({**base, **overrides})


def _run(sc: Scenario, policy):
    policy = make_policy(policy) if isinstance(policy, str) else policy
    return run_world(World(sc), policy), policy


def test_registered_and_validated():
    assert POLICIES["fuel_aware"] is FuelAwareTeam
    with pytest.raises(ConfigError, match="safety"):
        FuelAwareTeam(safety=0.5)


def test_fuel_model_matches_the_planner_on_a_relay_hop():
    """The closed-form estimate is within 15 % of the mesh-checked planner on a 30 m hop."""
    w = World(scenario())
    start = w.cave.floor_point(5.0, 0, 0.0)[0] + [0, 0, w.robot.radius_m]
    end = w.cave.floor_point(35.0, 0, 0.0)[0] + [0, 0, w.robot.radius_m]
    exact = float(w.plan_hops(start[None], end[None], np.array([0.5])).propellant_kg[0])
    est = FuelModel(w).trip_kg(start, end, 0.5)
    assert est == pytest.approx(exact, rel=0.15)


@pytest.mark.slow
def test_whole_team_maps_where_the_explorer_alone_runs_dry():
    """The paper's operation: one explorer images 120 m at 10 mm^2/px on its 0.5 kg, runs dry
    at the front while the first relay keeps nearly all of its own, and the mission ends short.
    The fuel-aware team reaches the goal with the same robots."""
    sc = scenario(**{"mission.resolution_mm2_per_px": 10.0})
    bb, _ = _run(sc, "bucket_brigade")
    assert bb.outcome != "complete"
    assert diagnose(bb)["limits"][0]["kind"] == "propellant"
    assert bb.fuel_kg.max() > 0.5 * bb.robot.propellant_kg  # fuel left behind, unused
    fa, policy = _run(sc, "fuel_aware")
    assert fa.outcome == "complete"
    # Nobody is stranded off its slot, and every robot is on the radio path at the end.
    for i in range(fa.n):
        k = policy.home[i]
        assert k >= 0 and np.linalg.norm(fa.pos[i] - policy.chain.point[k]) <= NEAR_SLOT_M
    assert (policy.state == HOLDING).all()
    assert fa.connected().all()


def test_failed_relay_is_replaced_by_the_spare_and_the_chain_holds():
    """A relay lost early: the spare (robot 4) takes its slot, the goal is still reached and
    every robot still alive has a radio route to Base 0."""
    sc = scenario(**{"team.n_robots": 7, "faults.losses": [{"t_s": 40.0, "robot": 1}]})
    w, policy = _run(sc, "fuel_aware")
    assert w.status[1] == FAILED
    assert policy.holder[1] == 4
    assert w.outcome == "complete"
    assert w.connected()[w.status != FAILED].all()


def test_without_a_spare_the_far_end_closes_the_gap():
    """No spare: the relay at the far end of the passage moves into the failed relay's slot,
    so the chain behind it stays whole."""
    sc = scenario(**{"faults.losses": [{"t_s": 40.0, "robot": 1}]})
    w, policy = _run(sc, "fuel_aware")
    assert policy.holder[1] == 3 and policy.abandoned[3]
    assert w.connected()[w.status != FAILED].all()
    assert w.delivered_fraction > 0.7
