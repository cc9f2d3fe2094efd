"""`caveswarm table4 --simulate --model ...`: the three simulated models, chosen by name."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from click.testing import CliRunner

from caveswarm.cli_mapping import table4_cmd
from caveswarm.errors import ConfigError
from caveswarm.missions import plan
from caveswarm.missions.full_map import full_map_scenario, full_map_search
from caveswarm.missions.table4 import cell_cave, cell_scenario, run_cell, simulate_models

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
    sc = cell_scenario(120.0, 80.0).with_overrides({"mission.coverage_fraction": 0.95})
    m = full_map_search(sc, workers=2)
    assert m["robots"] is not None and m["reason"] == "" and m["within_reach"]
    met = {n: o == "complete" for n, o, _, _ in m["trials"]}
    n = m["robots"]
    assert met[n] and all(not ok for k, ok in met.items() if k < n)
    assert n - 1 in met or n == 3  # the team one smaller was run and failed
    assert m["fuel_used_kg"] <= n * sc.team.propellant_kg
    assert m["reach_m"] >= m["need_m"]
    assert [t[0] for t in m["trials"]] == sorted(t[0] for t in m["trials"])


def test_full_map_is_the_planners_search() -> None:
    """full_map runs `missions.plan.smallest_team` on the full-map scenario: beyond one robot's
    reach it reports the planner's bound and reason, word for word, and runs no mission."""
    sc = cell_scenario(1000.0, 80.0).with_overrides({"mission.coverage_fraction": 0.95})
    m = run_cell((1000.0, 80.0, 0, "paper", None, "full_map"))
    cave = cell_cave(sc)  # the cave run_cell built, kept for the next cell of this length
    ref = plan.smallest_team(full_map_scenario(sc), workers=1, cave=cave)
    check = plan.feasibility(full_map_scenario(sc), cave)
    assert m["robots"] is None and ref.best is None and math.isnan(m["map_time_min"])
    assert m["reason"] == ref.reason and "propellant reaches 0.63 km" in m["reason"]
    assert (m["reach_m"], m["need_m"], m["chain_robots"]) == (
        check.reach_m,
        check.need_m,
        check.chain_robots,
    )
    assert m["reach_m"] < m["need_m"] and m["trials"] == [] and ref.trials == []
    assert full_map_scenario(sc).mission.policy_params["stops"] == "coverage"
    assert full_map_scenario(sc).team.propellant_limit


def test_cells_do_not_depend_on_the_worker_count() -> None:
    """Two resolutions of one length, both operations: one process (one cave shared by the
    four cells) and two worker processes give identical cells."""
    args = (["simulated_paper_ops", "simulated"], [120.0], [50.0, 80.0])
    one = simulate_models(*args, workers=1, progress=False)
    two = simulate_models(*args, workers=2, progress=False)
    assert one == two
    assert one["simulated"][(120.0, 50.0)] != one["simulated"][(120.0, 80.0)]
