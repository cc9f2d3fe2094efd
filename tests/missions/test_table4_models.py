"""`caveswarm table4 --simulate --model ...`: the three simulated models, chosen by name."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from click.testing import CliRunner

from caveswarm.cli_mapping import table4_cmd
from caveswarm.errors import ConfigError
from caveswarm.missions.full_map import full_map_scenario, smallest_team
from caveswarm.missions.table4 import cell_scenario, run_cell, simulate_models

CELL = ("--lengths", "120", "--resolutions", "80", "--workers", "1")


def run(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(table4_cmd, list(args))


def test_model_flag_selects_the_paper_operations() -> None:
    res = run("--simulate", "--model", "simulated_paper_ops", *CELL)
    assert res.exit_code == 0, res.output
    table = res.output.split("\n\n")[1]
    assert "ops" in table and "fit" not in table and " sim " not in table
    assert "simulated_paper_ops: where the time goes" in res.output
    assert "simulated: where the time goes" not in res.output
    assert "relays placed" in res.output and "| 120 | 80 |" in res.output


def test_simulate_alone_is_the_parallel_model() -> None:
    res = run("--simulate", *CELL)
    assert res.exit_code == 0, res.output
    assert "simulated: where the time goes" in res.output
    assert "simulated_paper_ops" not in res.output and "full_map" not in res.output


def test_paper_operations_cost_more_than_parallel_by_the_laying() -> None:
    runs = simulate_models(
        ["simulated_paper_ops", "simulated"], [120.0], [80.0], workers=1, progress=False
    )
    ops = runs["simulated_paper_ops"][(120.0, 80.0)]
    par = runs["simulated"][(120.0, 80.0)]
    assert ops["model"] == "simulated_paper_ops" and par["model"] == "simulated"
    saving = ops["map_time_min"] - par["map_time_min"]
    assert saving == pytest.approx(ops["laying_s"] / 60.0, abs=1.5)
    # The same cell run alone, in this process, gives the same numbers (no shared state).
    assert run_cell((120.0, 80.0, 0, "paper", None, "simulated_paper_ops")) == ops


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--simulate", "--model", "bogus"], "--model"),
        (["--model", "simulated,nope"], "--model"),
        (["--simulate", "--set", "mission.operations=serial"], "mission.operations"),
        (["--simulate", "--workers", "0"], "--workers"),
        (["--simulate", "--stops", "everywhere"], "stops"),
    ],
)
def test_bad_flags_are_one_line_exit_2(args, needle) -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "caveswarm",
            "table4",
            *args,
            "--lengths",
            "120",
            "--resolutions",
            "80",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_simulate_models_refuses_an_analytic_model() -> None:
    with pytest.raises(ConfigError) as exc:
        simulate_models(["paper_fit"], [120.0], [80.0], workers=1, progress=False)
    assert exc.value.field == "--model"


@pytest.mark.slow
def test_full_map_finds_the_smallest_team_within_the_budget() -> None:
    sc = full_map_scenario(
        cell_scenario(120.0, 80.0).with_overrides({"mission.coverage_fraction": 0.95})
    )
    res = smallest_team(sc)
    assert res.best is not None and res.reason == ""
    n = res.robots
    met = {k: m["outcome"] == "complete" for k, m in res.trials}
    assert met[n] and res.best["max_fuel_used_kg"] <= sc.team.propellant_kg + 1e-9
    assert n - 1 in met and not met[n - 1]  # one robot fewer was run, and failed
    assert res.reach_m >= res.need_m


@pytest.mark.slow
def test_full_map_beyond_one_robots_reach_has_no_team() -> None:
    m = run_cell((1000.0, 80.0, 0, "paper", None, "full_map"))
    assert m["robots"] is None and math.isnan(m["map_time_min"])
    assert m["reach_m"] < m["need_m"] and "propellant reaches" in m["reason"]
    assert m["trials"] == []  # ruled out by the bound: no mission needed
