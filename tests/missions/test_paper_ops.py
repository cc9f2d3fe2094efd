"""The paper's operations (`mission.operations = "paper"`): the relay chain laid one relay at a
time, each placement a hop and a turret-turn survey, then the explorer maps."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.missions import make_policy, run_mission
from caveswarm.missions.table4 import cell_scenario
from caveswarm.policies import BucketBrigade, PaperOps
from caveswarm.sim.run import run_world
from caveswarm.sim.world import World

# A short tube (four relay slots) at a coarse resolution: a few seconds a mission.
LENGTH_M, RES = 120.0, 80.0


def _scenario(operations: str | None) -> Scenario:
    sc = cell_scenario(LENGTH_M, RES)
    return sc if operations is None else sc.with_overrides({"mission.operations": operations})


@pytest.fixture(scope="module")
def paper_world():
    sc = _scenario("paper")
    policy = make_policy(sc.mission.policy, sc.mission.policy_params, sc.mission.operations)
    world = run_world(World(sc), policy)
    return world, policy


def test_the_chain_is_laid_one_relay_at_a_time(paper_world) -> None:
    world, policy = paper_world
    assert isinstance(policy, PaperOps) and len(policy.relays) >= 3
    log = world.log
    surveys = []
    for k, r in enumerate(policy.relays):
        moves = [
            e
            for e in log.events
            if e.robot == r and e.action in ("hop", "travel") and e.outcome == "started"
        ]
        panos = [
            e
            for e in log.events
            if e.robot == r and e.action == "panorama" and e.outcome == "started"
        ]
        assert len(panos) == 1, "each relay surveys its landing site exactly once"
        assert panos[0].t_s >= max(e.t_s for e in moves) - 1e-9  # after its last move
        if k:
            # The relay was sent only when the one before it had finished its survey (it
            # flew before only as part of the convoy, with the relay being placed then).
            own = [e for e in moves if e.t_s >= surveys[-1] - 1e-9]
            assert own, "a relay hops to its own slot after the previous survey"
            earlier = [e for e in moves if e.t_s < surveys[-1] - 1e-9]
            sent = [p["t_sent_s"] for p in policy.placements[:k]]
            assert all(any(abs(e.t_s - t) < 1e-9 for t in sent) for e in earlier)
        surveys.append(panos[0].t_s + world.rig.panorama_duration_s)
        # It stands at its slot, within the bucket brigade's tolerance.
        assert np.linalg.norm(world.pos[r] - policy.slots[k]) < 0.05 + 1e-9
    # The explorer moves only once the last relay's survey is over.
    e = policy.explorer
    first = min(
        ev.t_s
        for ev in log.events
        if ev.robot == e and ev.action in ("hop", "travel") and ev.outcome == "started"
    )
    assert first >= surveys[-1] - 1e-9


def test_the_dwell_is_accounted_in_the_breakdown() -> None:
    m = run_mission(_scenario("paper"), explorer_metrics=True)
    n = m["relays_placed"]
    assert n >= 3 and m["laying_cut_short"] == ""
    assert m["laying_dwell_s"] == pytest.approx(60.0 * n)  # one 60 s turret turn each
    assert m["laying_move_s"] > 0.0
    # Placements follow one another: the laying is the sum of its moves and dwells.
    assert m["laying_s"] == pytest.approx(m["laying_move_s"] + m["laying_dwell_s"])
    assert m["chain_laid_s"] == pytest.approx(m["descent_s"] + m["laying_s"])
    # The explorer's own time starts after the chain: its map time includes the laying.
    parallel = run_mission(_scenario(None), explorer_metrics=True)
    assert m["map_time_s"] > parallel["map_time_s"] + 0.9 * m["laying_s"]
    # The same 2R stops (their durations summed from clock times: equal to rounding).
    assert m["explorer_imaging_s"] == pytest.approx(parallel["explorer_imaging_s"], rel=1e-12)


def test_paper_operations_are_deterministic() -> None:
    a = run_mission(_scenario("paper"), explorer_metrics=True)
    b = run_mission(_scenario("paper"), explorer_metrics=True)
    assert a == b


def test_parallel_is_the_default_and_unchanged() -> None:
    sc = _scenario(None)
    assert sc.mission.operations == "parallel"
    assert isinstance(make_policy("bucket_brigade", {"stops": "paper"}), BucketBrigade)
    assert run_mission(sc) == run_mission(_scenario("parallel"))


@pytest.mark.parametrize("value", ["serial", "", 3, "PAPER"])
def test_bad_operations_name_the_field(value) -> None:
    with pytest.raises(ConfigError) as exc:
        Scenario.from_dict({"mission": {"operations": value}})
    assert exc.value.field == "mission.operations"
    with pytest.raises(ConfigError) as exc:
        make_policy("bucket_brigade", {}, "serial")
    assert exc.value.field == "mission.operations"


def test_paper_operations_need_a_policy_with_relay_slots() -> None:
    sc = _scenario("paper").with_overrides(
        {"mission.policy": "random", "mission.policy_params": {}}
    )
    with pytest.raises(ConfigError) as exc:
        run_mission(sc)
    assert exc.value.field == "mission.operations"
