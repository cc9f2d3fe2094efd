"""`caveswarm simulate` end to end: every output written and readable, user mistakes are one
line with exit status 2 and leave nothing behind."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from caveswarm.sim.events import EventLog

SHORT = [
    "paper_250m",
    "--set",
    "cave.length_m=120",
    "--set",
    "team.n_robots=6",
    "--set",
    "mission.resolution_mm2_per_px=50",
    "--set",
    "mission.policy=bucket_brigade",
    "--set",
    "mission.policy_params.stops=paper",
]
OUTPUTS = {
    "summary.json",
    "events.jsonl",
    "coverage_vs_time.csv",
    "plan.png",
    "long_section.png",
    "timeline.png",
    "coverage_vs_time.png",
    "mission.gif",
    "faces.npz",
    "mission.html",
}


def simulate(*args, cwd=None):
    # cli_sim's __main__ is the main group with `simulate` added (before cli.py registers it).
    return subprocess.run(
        [sys.executable, "-m", "caveswarm.cli_sim", "simulate", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "run"
    res = simulate(*SHORT, "--out", str(out))
    assert res.returncode == 0, res.stderr
    return res, out


def test_writes_every_output_and_prints_the_summary(mission):
    res, out = mission
    assert {p.name for p in out.iterdir()} == OUTPUTS
    for row in (
        "outcome",
        "mission time",
        "robots",
        "coverage delivered",
        "fuel used",
        "bytes delivered",
        "failures",
    ):
        assert row in res.stdout
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["robots"] == 6 and summary["time_s"] > 0


@pytest.mark.parametrize(
    "name", ["plan.png", "long_section.png", "timeline.png", "coverage_vs_time.png"]
)
def test_figures_are_pngs_with_content(mission, name):
    _, out = mission
    with Image.open(out / name) as im:
        assert im.format == "PNG"
        w, h = im.size
        pixels = np.asarray(im.convert("RGB"))[::3, ::3]
    assert w >= 800 and h >= 300
    # A blank or single-colour canvas fails both: a drawn figure has many colours and contrast.
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50
    assert pixels.std() > 20


def test_animation_has_frames_that_change(mission):
    _, out = mission
    with Image.open(out / "mission.gif") as im:
        assert im.format == "GIF" and im.n_frames >= 20
        im.seek(0)
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB")).copy()
    assert (first != last).any(axis=2).mean() > 0.001


def test_event_log_round_trips(mission, tmp_path):
    _, out = mission
    log = EventLog.load(out / "events.jsonl")
    assert len(log) > 20
    again = log.save(tmp_path / "again.jsonl")
    assert again.read_bytes() == (out / "events.jsonl").read_bytes()
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["panoramas"] == len(log.select(action="panorama", outcome="done"))
    assert max(e.t_s for e in log) == pytest.approx(summary["time_s"])


def test_coverage_curve_ends_at_the_worlds_delivered_fraction(mission):
    _, out = mission
    rows = np.loadtxt(out / "coverage_vs_time.csv", delimiter=",", skiprows=1)
    summary = json.loads((out / "summary.json").read_text())["summary"]
    t, imaged, delivered = rows.T
    assert (np.diff(t) > 0).all() and (np.diff(delivered) >= 0).all()
    assert (delivered <= imaged + 1e-9).all()  # nothing arrives before it is imaged
    assert delivered[-1] == pytest.approx(summary["delivered_fraction"], abs=1e-6)
    assert imaged[-1] == pytest.approx(summary["imaged_fraction"], abs=1e-6)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["no_such_scenario"], "scenario"),
        (["missing.toml"], "scenario"),
        (["paper_250m", "--policy", "greedy"], "--policy"),
        (["paper_250m", "--set", "cave.length_m"], "--set"),
        (["paper_250m", "--set", "=3"], "--set"),
        (["paper_250m", "--set", "cave..x=3"], "--set"),
        (["paper_250m", "--set", "mission.bogus=1"], "mission.bogus"),
        (["paper_250m", "--set", "team.n_robots=-4"], "team.n_robots"),
        (["paper_250m", "--out", "no/such/dir/out"], "--out"),
        (["paper_250m", "--out", "a_file"], "--out"),
    ],
)
def test_user_mistakes_are_one_line_exit_2_and_leave_nothing(
    tmp_path, monkeypatch, capsys, args, needle
):
    # In process, through the same entry point as the console script (a subprocess each would
    # spend most of its time importing).
    from caveswarm.cli import cli, main
    from caveswarm.cli_sim import simulate_cmd

    cli.add_command(simulate_cmd)
    (tmp_path / "a_file").write_text("x")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", *args])
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
