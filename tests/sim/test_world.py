"""The world: exact time accounting, conservation, delivery, determinism, faults."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from caveswarm.cave.passage import along_passage
from caveswarm.config import Scenario
from caveswarm.errors import CaveswarmError, ConfigError
from caveswarm.missions import run_mission
from caveswarm.policies import BucketBrigade
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.run import run_world
from caveswarm.sim.world import FAILED, World


def scenario(**overrides) -> Scenario:
    base = {"cave.length_m": 120.0, "team.n_robots": 6, "mission.resolution_mm2_per_px": 30.0,
            "mission.policy": "bucket_brigade", "mission.policy_params": {"stops": "paper"}}
    return Scenario.load("paper_250m").with_overrides({**base, **overrides})


@pytest.fixture(scope="module")
def finished_world() -> World:
    return run_world(World(scenario()), BucketBrigade(stops="paper"))


def test_every_robot_second_is_accounted_for(finished_world):
    w = finished_world
    np.testing.assert_allclose(w.time_in_s.sum(axis=1), w.t, rtol=0, atol=1e-6)
    assert w.time_in_s[:, 4].sum() == pytest.approx(60.0 * w.summary()["panoramas"])


def test_fuel_and_bytes_are_conserved(finished_world):
    w = finished_world
    spent = sum(e.detail.get("propellant_kg", 0.0) for e in w.log if e.outcome == "started")
    assert spent == pytest.approx(w.n * w.robot.propellant_kg - w.fuel_kg.sum(), rel=1e-9)
    assert (w.fuel_kg >= 0).all()
    assert w.transport.conserved()
    ledger = w.transport.ledger()
    assert ledger["generated"] == ledger["delivered"] > 0


def test_plan_runs_to_its_end_and_reports(finished_world):
    s = finished_world.summary()
    assert s["outcome"] == "plan_done"
    assert 0.3 < s["delivered_fraction"] <= 1.0
    assert s["delivered_fraction"] == pytest.approx(s["imaged_fraction"])
    assert finished_world.last_delivery_s <= finished_world.t


def test_only_delivered_data_counts():
    # Every radio dies at once: robots still image, but nothing reaches Base 0.
    w = run_world(World(scenario(**{"faults.radio_mtbf_s": 1e-6})), BucketBrigade(stops="paper"))
    s = w.summary()
    assert s["imaged_fraction"] > 0.05  # what Base 1 alone keeps in radio reach
    assert s["delivered_fraction"] == 0.0
    assert s["bytes_delivered"] == 0 and s["bytes_dropped"] > 0
    assert w.transport.conserved()


def test_same_seed_same_mission_in_another_process(finished_world):
    again = run_world(World(scenario()), BucketBrigade(stops="paper"))
    assert again.log.digest() == finished_world.log.digest()
    code = ("from caveswarm.config import Scenario; from caveswarm.sim.world import World;"
            "from caveswarm.policies import BucketBrigade; from caveswarm.sim.run import run_world;"
            f"s = Scenario.from_dict({json.dumps(scenario().model_dump())!r} and "
            f"__import__('json').loads({json.dumps(json.dumps(scenario().model_dump()))}));"
            "print(run_world(World(s), BucketBrigade(stops='paper')).log.digest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == finished_world.log.digest()
    other = run_world(World(scenario(seed=9)), BucketBrigade(stops="paper"))
    assert other.log.digest() != finished_world.log.digest()


def test_faults_never_crash_and_are_counted():
    s = scenario(**{"faults.robot_mtbf_s": 600.0, "faults.hard_landing_failure_prob": 0.5,
                    "faults.radio_mtbf_s": 900.0,
                    "faults.rockfalls": [{"t_s": 300.0, "station_m": 60.0}],
                    "faults.losses": [{"robot": 0, "t_s": 30.0}], "team.n_robots": 8})
    w = run_world(World(s), BucketBrigade(stops="paper"))
    assert w.done
    failed = w.log.select(action="robot", outcome="failed")
    assert len(failed) == int((w.status == FAILED).sum()) >= 1
    assert w.log.select(action="rockfall")
    np.testing.assert_allclose(w.time_in_s.sum(axis=1), w.t, atol=1e-6)
    assert w.transport.conserved()


def test_refused_actions_cost_nothing():
    w = World(scenario())
    acts = Actions.none(w.n).set(np.arange(w.n), Act.DESCEND)
    w.step(acts)
    while not w.free.all():
        w.step()
    fuel = w.fuel_kg.copy()
    t = w.t
    bad = Actions.none(w.n).set(0, Act.HOP, np.array([[50.0, 40.0, 0.15]]))  # off the cave
    bad.set(1, Act.DESCEND)  # already down
    events = w.step(bad)
    refused = [e for e in events if e.outcome == "refused"]
    assert {e.robot for e in refused} == {0, 1}
    np.testing.assert_array_equal(w.fuel_kg, fuel)
    assert w.t > t


def test_busy_robots_ignore_new_orders():
    w = World(scenario())
    w.step(Actions.none(w.n).set(np.arange(w.n), Act.DESCEND))
    w.step(Actions.none(w.n).set(0, Act.PANORAMA).set(1, Act.HOLD, duration_s=5.0))
    until = w.busy_until[0]
    assert not w.free[0]  # the clock stopped when robot 1 finished its hold
    w.step(Actions.none(w.n).set(0, Act.HOLD, duration_s=5.0))
    assert w.busy_until[0] == until


def test_feasibility_answers_match_what_the_world_does():
    """hops_feasible says yes exactly for the hops the World then starts."""
    w = World(scenario())
    w.step(Actions.none(w.n).set(np.arange(w.n), Act.DESCEND))
    while not w.free.all():
        w.step()
    assert not w.descent_feasible(np.arange(w.n)).any()  # all down already
    targets = along_passage(w.cave, w.pos, np.linspace(-30.0, 30.0, w.n), 0.0,
                            w.robot.radius_m)
    targets[0] = [50.0, 40.0, 0.15]  # off the cave
    ok = w.hops_feasible(np.arange(w.n), targets)
    hop = np.flatnonzero(np.isfinite(targets).all(axis=1))
    events = w.step(Actions.none(w.n).set(hop, Act.HOP, targets[hop]))
    started = {e.robot for e in events if e.action == "hop" and e.outcome == "started"}
    assert started == set(np.flatnonzero(ok))
    assert not ok[0] and ok.any()


def test_bad_actions_and_finished_world_raise():
    w = World(scenario())
    with pytest.raises(ConfigError, match="actions"):
        w.step(Actions.none(w.n + 1))
    with pytest.raises(ConfigError, match="duration"):
        w.step(Actions.none(w.n).set(0, Act.HOLD, duration_s=-1.0))
    w.done = True
    with pytest.raises(CaveswarmError):
        w.step()


def test_bucket_brigade_maps_the_250m_paper_cave_fully():
    s = Scenario.load("paper_250m").with_overrides({
        "mission.resolution_mm2_per_px": 50.0, "team.propellant_limit": False,
        "mission.policy": "bucket_brigade"})
    m = run_mission(s)
    assert m["outcome"] == "complete"
    assert m["delivered_fraction"] >= 0.95


def test_simulated_table4_cell_is_reproducible():
    s = scenario(**{"cave.length_m": 250.0, "team.n_robots": "auto",
                    "mission.resolution_mm2_per_px": 80.0, "team.propellant_limit": False})
    a, b = run_mission(s), run_mission(s)
    assert a == b
    assert a["robots"] == 11
