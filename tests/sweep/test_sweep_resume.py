"""A real `caveswarm sweep` process killed with SIGKILL mid-run, then run again: nothing lost,
nothing duplicated, and the database intact."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time

from sweep_helpers import cli_module, run_cli, sweep_env

from caveswarm.sweep.grid import load_sweep
from caveswarm.sweep.store import Store

SWEEP = """
run = "sweep_runfns:slow_table4"
base = "paper_250m"
seeds = 4
[vary]
cave.length_m = [250, 500]
mission.resolution_mm2_per_px = [5, 10, 20, 30, 50]
"""


def stored(db) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as conn:
            return conn.execute("SELECT count(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # the schema is not there yet
        return 0


def test_killed_sweep_resumes_without_loss_or_duplicates(tmp_path, write_sweep):
    path = write_sweep(SWEEP, name="slow")
    db = tmp_path / "slow.db"
    keys = {r.key for r in load_sweep(path).runs()}
    assert len(keys) == 40
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            cli_module(),
            "sweep",
            str(path),
            "--db",
            str(db),
            "--workers",
            "2",
            "--quiet",
        ],
        env=sweep_env(),
        cwd=tmp_path,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        # Wait until some runs are stored, whatever the machine's speed (not a timing assertion:
        # the deadline only stops a hung test).
        deadline = time.monotonic() + 90
        while stored(db) < 8 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        # SIGKILL the whole session: the sweep, its fork server and its workers, mid-run.
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    with Store(db) as store:
        assert store.integrity_ok()
        before = {r.key: r for r in store.runs()}
    assert 8 <= len(before) < 40
    assert set(before) <= keys and all(r.status == "ok" for r in before.values())

    out = run_cli("sweep", str(path), "--db", str(db), "--workers", "2", "--quiet", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"{len(before)} already stored, {40 - len(before)} ok, 0 failed" in out.stdout
    with Store(db) as store:
        assert store.integrity_ok()
        after = store.runs()
    assert len(after) == 40 and {r.key for r in after} == keys  # none lost, none twice
    for r in after:
        if r.key in before:  # finished before the kill: kept, not run again
            assert r.started_at == before[r.key].started_at
            assert r.metrics == before[r.key].metrics


def test_cli_lists_runs_and_reports_mistakes_in_one_line(tmp_path, write_sweep):
    path = write_sweep(SWEEP.replace("seeds = 4", "seeds = 1"), name="slow")
    out = run_cli("sweep", str(path), "--list", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 10 and all(line.endswith("[pending]") for line in lines)
    assert "cave.length_m=250 mission.resolution_mm2_per_px=5" in lines[0]
    bad = write_sweep(SWEEP.replace("[5, 10,", "[-5, 10,"), name="bad")
    for args, needle in [
        ([str(bad)], "vary.mission.resolution_mm2_per_px = -5"),
        ([str(tmp_path / "missing.toml")], "sweep = "),
        ([str(path), "--workers", "0"], "--workers = 0"),
    ]:
        out = run_cli("sweep", *args, cwd=tmp_path)
        assert out.returncode == 2, (args, out.stdout, out.stderr)
        assert needle in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (tmp_path / "results").exists()  # nothing written for a mistake, nor a list
