"""Bad input never costs a traceback or the work: each failure the fuzzing of the CLI, the
scenario and sweep files found, refused in one line (exit 2) before anything runs."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.outputs import atomic_write, check_output
from tests.cli_contract import call, files_under

SCENARIO = "paper_250m"
LONG = "x" * 300
# A folder no one can write into, root included (a virtual file system).
UNWRITABLE = "/proc" if Path("/proc/self").exists() else None
needs_proc = pytest.mark.skipif(UNWRITABLE is None, reason="needs Linux /proc")


# --- click's usage errors -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, words",
    [
        (("relays", "--seed", "3.5"), ("--seed", "3.5", "caveswarm relays --help")),
        (("relays", "--bogus"), ("--bogus", "--help")),
        (("simulate",), ("SCENARIO", "caveswarm simulate --help")),
        (("no-such-command",), ("no-such-command", "caveswarm --help")),
        (("table4", "--workers", "x"), ("--workers",)),
    ],
)
def test_usage_errors_are_one_line_with_the_help_hint(argv, words):
    call(*argv).assert_refused(*words)


# --- files that are not UTF-8 ------------------------------------------------------------------
def test_scenario_files_utf16_and_latin1_refused_bom_accepted(tmp_path):
    text = (Path("scenarios") / f"{SCENARIO}.toml").read_text()
    utf16 = tmp_path / "notepad.toml"
    utf16.write_bytes(text.encode("utf-16"))  # what Windows Notepad saves: a BOM, then UTF-16
    call("simulate", str(utf16), "--quiet").assert_refused("UTF-16", "UTF-8")
    latin1 = tmp_path / "latin1.toml"
    latin1.write_bytes(('name = "Caverne de l\'\xe9t\xe9"\n').encode("latin-1"))
    call("simulate", str(latin1), "--quiet").assert_refused("not UTF-8")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert Scenario.load(bom) == Scenario.load(Path("scenarios") / f"{SCENARIO}.toml")


def test_sweep_files_utf16_refused_bom_accepted(tmp_path):
    from caveswarm.sweep.grid import load_sweep

    text = 'base = "paper_250m"\n[vary]\nmission.resolution_mm2_per_px = [5, 10]\n'
    (tmp_path / "w.toml").write_bytes(text.encode("utf-16"))
    call("sweep", str(tmp_path / "w.toml"), "--db", str(tmp_path / "w.db")).assert_refused("UTF-16")
    assert not (tmp_path / "w.db").exists()
    (tmp_path / "b.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert len(load_sweep(tmp_path / "b.toml").runs()) == 2


# --- outputs, checked before the work ----------------------------------------------------------
@needs_proc
@pytest.mark.parametrize(
    "argv, field",
    [
        (("simulate", SCENARIO, "--quiet", "--out", "/proc/run"), "--out"),
        (("generate", "--length", "50", "-o", "/proc/cave.glb"), "--output"),
        (("generate", "--length", "50", "--preview", "/proc/cave.png"), "--preview"),
        (("table4", "--plot", "/proc/t4.png"), "--plot"),
        (("report", "missing.db", "-o", "/proc/r.md"), "--output"),
        (("report", "missing.db", "--plot", "/proc/r.png"), "--plot"),
        (("figures", "--out", "/proc/figs"), "--out"),
    ],
)
def test_unwritable_outputs_refused_before_any_work(argv, field, tmp_path):
    res = call(*argv, cwd=tmp_path)
    res.assert_refused(field, "not writable")
    assert res.out == ""  # nothing was simulated, generated or tabulated first
    assert files_under(tmp_path) == set()


@pytest.mark.parametrize(
    "argv, field",
    [
        (("simulate", SCENARIO, "--quiet", "--out", LONG), "--out"),
        (("generate", "--length", "50", "-o", LONG + ".glb"), "--output"),
        (("table4", "--plot", LONG + ".png"), "--plot"),
        (("generate", "--length", "50", "-o", "missing/cave.glb"), "--output"),
        (("generate", "--length", "50", "-o", "cave.txt"), "--output"),
    ],
)
def test_illegal_output_names_refused_before_any_work(argv, field, tmp_path):
    res = call(*argv, cwd=tmp_path)
    res.assert_refused(field)
    assert res.out == "" and files_under(tmp_path) == set()


@pytest.mark.parametrize(
    "argv",
    [
        ("simulate", SCENARIO, "--quiet", "--out", ""),  # click reads "" as the current folder
        ("generate", "--length", "50", "-o", ""),
        ("figures", "--out", ""),
        ("report", "missing.db", "-o", ""),
    ],
)
def test_empty_paths_refused(argv, tmp_path):
    res = call(*argv, cwd=tmp_path)
    res.assert_refused("must not be empty", "--help")
    assert res.out == "" and files_under(tmp_path) == set()


def test_a_failed_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "table.md"
    target.write_text("old\n")

    def full_disk(tmp: Path) -> None:
        tmp.write_text("half a tab")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(ConfigError, match="No space left"):
        atomic_write(target, full_disk, "--output")
    assert target.read_text() == "old\n" and files_under(tmp_path) == {"table.md"}
    atomic_write(target, lambda tmp: tmp.write_text("new\n"), "--output")
    assert target.read_text() == "new\n" and files_under(tmp_path) == {"table.md"}


def test_check_output_needs_free_space(tmp_path):
    with pytest.raises(ConfigError, match="bytes free"):
        check_output(tmp_path / "x.csv", "--output", need_bytes=1 << 62)
    with pytest.raises(ConfigError, match="is a folder"):
        check_output(tmp_path, "--output")


# --- values that passed validation and failed later --------------------------------------------
@pytest.mark.parametrize(
    "argv, words",
    [
        (("generate", "--seed", "-1"), ("--seed", "-1")),
        (("relays", "--seed", "-1"), ("--seed",)),
        (("relays", "--range", "1e-300"), ("--range",)),
        (("relays", "--range", "nan"), ("--range",)),
        (("relays", "--cave", ""), ("--cave",)),
        (("relays", "--cave", "nothere.glb"), ("nothere.glb",)),
    ],
)
def test_command_values_refused(argv, words):
    res = call(*argv)
    res.assert_refused(*words)
    assert res.out == ""


@pytest.mark.parametrize(
    "setting, field",
    [
        ("mission.resolution_mm2_per_px=0.1", "mission.resolution_mm2_per_px"),
        ("team.robot.radius_m=10", "team.robot.radius_m"),
        ("radio.buffer_bytes=1e23", "radio.buffer_bytes"),
        ("radio.buffer_bytes=1000000000000000000", "radio.buffer_bytes"),
        ("cave.station_step_m=[1]", "cave.station_step_m"),
        ("team.propellant_kg=5.0", "team.propellant_kg"),
        ("team.n_robots=2", "team.n_robots"),
        ("seed=false", "seed"),
        ("team.propellant_kg=true", "team.propellant_kg"),
        ("faults.rockfalls=[{t_s=60, station_m=40, passage=3}]", "faults.rockfalls.0.passage"),
        ("faults.rockfalls=[{t_s=60, station_m=-1e9}]", "faults.rockfalls.0.station_m"),
        ("faults.losses=[{t_s=60, robot=9}]", "faults.losses.0.robot"),
        ("radio.params={t_s=-1}", "radio.params"),  # found by the campaign: refused after the cave
        ("radio.params.rate_bps=-1", "radio.params.rate_bps"),
        ("mission.time_limit_s=1e300", "mission.time_limit_s"),
        ("radio.range_m=1e-300", "radio.range_m"),
    ],
)
def test_scenario_combinations_refused_before_the_mission(setting, field):
    sets = [setting] + (["team.n_robots=11"] if "losses" in setting else [])
    res = call("simulate", SCENARIO, "--quiet", *[a for s in sets for a in ("--set", s)])
    res.assert_refused(field)
    assert res.out == ""


def test_finest_resolution_the_cave_allows_is_accepted():
    # The bound is geometry, not a guess: just above it is valid, just below is not.
    with pytest.raises(ConfigError, match=r"at least (\S+) mm\^2/px") as err:
        Scenario.from_dict({"mission": {"resolution_mm2_per_px": 0.1}})
    finest = float(err.value.allowed.split("at least ")[1].split()[0])
    Scenario.from_dict({"mission": {"resolution_mm2_per_px": finest}})
    for f in sorted(Path("scenarios").glob("*.toml")):
        Scenario.load(f)  # every shipped scenario passes the combined checks


def test_seed_false_in_a_file_is_refused(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("seed = false\n")
    with pytest.raises(ConfigError, match="seed"):
        Scenario.load(f)


def test_table4_refuses_what_it_would_ignore():
    call("table4", "--simulate", "--set", "cave.length_m=-5").assert_refused(
        "cave.length_m", "--lengths"
    )
    call("table4", "--set", "cave.sinuosity=1.2").assert_refused("--simulate")
    call("table4", "--simulate", "--set", "team.n_robots=2").assert_refused("team.n_robots")


def test_sweep_refuses_an_invalid_run_before_the_first_starts(tmp_path):
    for vary in ("team.propellant_kg = [0.3, 5.0]", "team.n_robots = [11, 2]"):
        (tmp_path / "s.toml").write_text(f'base = "paper_250m"\n[vary]\n{vary}\n')
        res = call("sweep", str(tmp_path / "s.toml"), "--db", str(tmp_path / "s.db"))
        res.assert_refused("vary.team.", "run 1")
        assert files_under(tmp_path) == {"s.toml"}  # no database: nothing was started


# --- resource bounds ---------------------------------------------------------------------------
def test_a_cave_too_big_for_memory_is_refused_with_its_estimate():
    from caveswarm.cave.budget import memory_estimate_bytes
    from caveswarm.cave.spec import preset

    spec = preset("paper", length_m=200_000.0)
    # The fit of docs (cave/budget.py): 200 km of the paper tube needs about 20 GB.
    assert 19e9 < memory_estimate_bytes(spec) < 21.5e9
    # 200 km plus 200 branches of 50 km: about 1 TB, more than any machine this runs on.
    res = call("generate", "--length", "200000", "--n-branches", "200", "--branch-length",
               "50000", "--branch-scale", "0.5")  # fmt: skip
    res.assert_refused("cave.length_m", "GB of memory")
    assert res.out == ""
