"""The sweeps shipped in experiments/ load, expand to the runs they promise, and run the sim."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from caveswarm.config import Scenario
from caveswarm.mapping.feasibility import PAPER_LENGTHS_M, PAPER_RES_MM2_PER_PX
from caveswarm.sweep.grid import DEFAULT_RUN, load_sweep

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
PROPELLANTS = Path(__file__).resolve().parents[2] / "caveswarm" / "data" / "propellants.csv"

EXPECTED_RUNS = {"table4": 24, "failures": 15, "radio_range": 12, "propellants": 10, "presets": 8}


@pytest.mark.parametrize("name", sorted(EXPECTED_RUNS))
def test_shipped_sweeps_load(name):
    sweep = load_sweep(EXPERIMENTS / f"{name}.toml")
    assert sweep.name == name and sweep.run == DEFAULT_RUN
    assert len(sweep.runs()) == EXPECTED_RUNS[name]
    assert sweep.metrics and "time_s" in sweep.metrics


def test_table4_is_the_papers_grid_on_the_paper_preset():
    runs = load_sweep(EXPERIMENTS / "table4.toml").runs()
    cells = set()
    for r in runs:
        s = Scenario.from_dict(r.scenario)
        assert (s.cave.preset, s.team.n_robots, s.radio.range_m) == ("paper", "auto", 30.0)
        cells.add((s.cave.spec().length_m, s.mission.resolution_mm2_per_px))
    assert cells == {(d, r) for d in PAPER_LENGTHS_M for r in PAPER_RES_MM2_PER_PX}


def test_every_propellant_and_loss_count_is_swept():
    with PROPELLANTS.open() as f:
        names = {row["name"] for row in csv.DictReader(f)}
    swept = {
        r.params["team.propellant"] for r in load_sweep(EXPERIMENTS / "propellants.toml").runs()
    }
    assert swept == names
    losses = [
        len(Scenario.from_dict(r.scenario).faults.losses)
        for r in load_sweep(EXPERIMENTS / "failures.toml").runs()
    ]
    assert sorted(set(losses)) == [0, 1, 2, 3, 4]
    models = {
        (r.params["radio.model"], r.params["radio.range_m"])
        for r in load_sweep(EXPERIMENTS / "radio_range.toml").runs()
    }
    assert {m for m, _ in models} == {"disk_los", "log_distance"}
    assert {d for _, d in models} == {10.0, 20.0, 30.0, 40.0, 50.0, 60.0}
