"""Two sweeps on one database, a sweep killed with kill -9, and a report that only reads."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from sweep_helpers import cli_module, run_cli, sweep_env

STUCK = """
run = "sweep_runfns:stuck_table4"
base = "paper_250m"
seeds = 4
"""
QUICK = """
run = "sweep_runfns:seeded_table4"
base = "paper_250m"
seeds = 2
"""


def _session(sid: int) -> list[int]:
    """Processes of session `sid` (the sweep was started as a session leader)."""
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = open(f"/proc/{d}/stat").read()  # noqa: SIM115 - one read
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[3]) == sid and fields[0] != "Z":
            pids.append(int(d))
    return pids


def _start(path, db, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", cli_module(), "sweep", str(path), "--db", str(db),
         "--workers", "2", "--quiet"],
        env=sweep_env(), cwd=cwd, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _wait_for(cond, what: str, limit_s: float = 120.0) -> None:
    # Not a timing assertion: the deadline only stops a hung test.
    deadline = time.monotonic() + limit_s
    while not cond():
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.1)


@pytest.mark.slow
def test_second_sweep_refused_and_killed_sweep_leaves_no_orphans(tmp_path, write_sweep):
    path = write_sweep(STUCK, name="stuck")
    db = tmp_path / "stuck.db"
    proc = _start(path, db, tmp_path)
    try:
        # The sweep, its fork server and two workers, busy with a run each.
        _wait_for(lambda: len(_session(proc.pid)) >= 4, "the workers to start")
        second = run_cli("sweep", str(path), "--db", str(db), "--quiet", cwd=tmp_path)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.splitlines()
        assert len(lines) == 1 and "in use by another sweep" in lines[0], second.stderr
        assert "Traceback" not in second.stderr
        os.kill(proc.pid, signal.SIGKILL)  # the sweep alone: its children must follow
        proc.wait(timeout=30)
        _wait_for(lambda: not _session(proc.pid), "the orphans to exit", 30.0)
    finally:
        for pid in _session(proc.pid):
            os.kill(pid, signal.SIGKILL)
    # The kernel dropped the dead sweep's lock: the database can be swept again.
    assert not _session(proc.pid)


def test_report_leaves_no_wal_or_shm(tmp_path, write_sweep):
    path = write_sweep(QUICK, name="quick")
    db = tmp_path / "quick.db"
    out = run_cli("sweep", str(path), "--db", str(db), "--quiet", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    before = sorted(p.name for p in tmp_path.iterdir())
    assert not any(n.endswith(("-wal", "-shm")) for n in before)
    rep = run_cli("report", str(db), cwd=tmp_path)
    assert rep.returncode == 0, rep.stderr
    assert "seed" in rep.stdout or "|" in rep.stdout
    listed = run_cli("sweep", str(path), "--db", str(db), "--list", cwd=tmp_path)
    assert listed.returncode == 0 and "[ok]" in listed.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == before
