"""A mission short of its goal says why: the limits named, how far it got, what to run next."""

from __future__ import annotations

import json

from click.testing import CliRunner

from caveswarm.cli import cli
from caveswarm.config import Scenario
from caveswarm.missions import make_policy
from caveswarm.sim.diagnosis import diagnose
from caveswarm.sim.run import run_world
from caveswarm.sim.world import World


def _run(policy: str = "fuel_aware", **overrides) -> World:
    base = {"cave.length_m": 90.0, "team.n_robots": 5, "mission.resolution_mm2_per_px": 30.0}
    sc = Scenario.load("paper_250m").with_overrides({**base, **overrides})
    return run_world(World(sc), make_policy(policy))


def test_out_of_propellant_names_the_robots_and_where():
    w = _run("bucket_brigade", **{"team.propellant_kg": 0.03})
    d = diagnose(w, "scenarios/paper_250m.toml")
    assert not d["goal_reached"]
    kinds = [lim["kind"] for lim in d["limits"]]
    assert kinds[0] == "propellant"
    dry = d["limits"][0]["robots"]
    assert dry and all(0 <= r["robot"] < w.n and r["station_m"] <= 90.5 for r in dry)
    assert d["suggest"] == "caveswarm plan scenarios/paper_250m.toml"
    assert "out of propellant" in d["text"] and "caveswarm plan" in d["text"]
    assert 0.0 <= d["reach"]["delivered_wall_m"] <= d["reach"]["main_length_m"]


def test_base_cut_off_from_the_rim_is_a_radio_limit():
    # A 9 m radio cannot bridge the 10 m shaft plus the rim offset: nothing reaches Base 0.
    w = _run(**{"radio.range_m": 9.0})
    d = diagnose(w)
    radio = [lim for lim in d["limits"] if lim["kind"] == "radio"]
    assert radio and radio[0]["base1_cut_off"]
    assert "no radio route from Base 1 to Base 0" in radio[0]["text"]


def test_time_limit_is_named():
    w = _run(**{"mission.time_limit_s": 120.0})
    assert w.outcome == "time_limit"
    d = diagnose(w)
    assert "time_limit" in [lim["kind"] for lim in d["limits"]]


def test_a_mission_that_reaches_its_goal_has_no_limits():
    w = _run()
    assert w.outcome == "complete"
    d = diagnose(w)
    assert d["goal_reached"] and d["limits"] == [] and d["suggest"] is None


def test_simulate_prints_and_saves_the_diagnosis(tmp_path):
    args = [
        "simulate",
        "paper_250m",
        "--policy",
        "bucket_brigade",
        "--quiet",
        "--no-animation",
        "--set",
        "cave.length_m=90",
        "--set",
        "team.n_robots=5",
        "--set",
        "mission.resolution_mm2_per_px=30",
        "--set",
        "team.propellant_kg=0.03",
        "--out",
        str(tmp_path / "run"),
    ]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    assert "out of propellant" in res.output
    assert "caveswarm plan paper_250m" in res.output
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["diagnosis"]["limits"][0]["kind"] == "propellant"
