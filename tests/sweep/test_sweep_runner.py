"""Running sweeps in-process on the local pool: results stored, failures recorded, resume."""

from __future__ import annotations

import sqlite3

import pytest

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.sweep.grid import sweep_from_dict
from caveswarm.sweep.runner import execute, run_sweep
from caveswarm.sweep.store import Store

SEEDED = "sweep_runfns:seeded_table4"


def small(run: str = SEEDED, **extra) -> dict:
    return {
        "run": run,
        "base": "paper_250m",
        "seeds": 2,
        "vary": {"cave.length_m": [250, 500], "mission.resolution_mm2_per_px": [5, 30, 80]},
        **extra,
    }


def test_every_run_is_stored_with_its_metrics(tmp_path):
    import sweep_runfns

    sweep = sweep_from_dict(small(), name="small")
    summary = run_sweep(sweep, tmp_path / "r.db", workers=2, progress=False)
    assert (summary.total, summary.ok, summary.failed, summary.skipped) == (12, 12, 0, 0)
    with Store(tmp_path / "r.db") as store:
        assert store.integrity_ok()
        records = store.runs()
        meta = store.meta()
    assert [r.index for r in records] == list(range(12))
    for run, rec in zip(sweep.runs(), records, strict=True):
        assert (rec.key, rec.params, rec.seed, rec.status) == (run.key, run.params, run.seed, "ok")
        # The pool's numbers are the function's own, bit for bit.
        assert rec.metrics == sweep_runfns.seeded_table4(Scenario.from_dict(run.scenario))
        assert rec.duration_s >= 0 and rec.worker and rec.code_version.startswith("0.")
    # Replicates differ (the seed reaches the run), the same seed does not.
    times = {
        (r.params["cave.length_m"], r.params["mission.resolution_mm2_per_px"], r.seed): r.metrics[
            "time_s"
        ]
        for r in records
    }
    assert times[(250, 5, 0)] != times[(250, 5, 1)]
    assert meta["sweep"]["run"] == SEEDED and meta["sweep"]["name"] == "small"
    assert "created_at" in meta and meta["code_version"].startswith("0.")


def test_failed_runs_are_recorded_and_the_sweep_goes_on(tmp_path):
    sweep = sweep_from_dict(small(run="sweep_runfns:fragile_table4"))
    summary = run_sweep(sweep, tmp_path / "r.db", workers=2, progress=False)
    assert (summary.ok, summary.failed) == (8, 4)  # resolution 80: 2 lengths x 2 seeds
    with Store(tmp_path / "r.db") as store:
        failed = store.runs(status="failed")
        ok = store.runs(status="ok")
    assert {r.params["mission.resolution_mm2_per_px"] for r in failed} == {80}
    for r in failed:
        assert r.error.startswith("ValueError: resolution 80.0 mm^2/px is outside")
        assert "fragile_table4" in r.error and r.metrics == {}
    assert all(r.error is None and "time_s" in r.metrics for r in ok)
    assert sorted(i for i, _ in summary.errors) == sorted(r.index for r in failed)


def test_rerun_skips_finished_runs_and_retries_failed_on_request(tmp_path):
    db = tmp_path / "r.db"
    sweep = sweep_from_dict(small(run="sweep_runfns:fragile_table4"))
    first = run_sweep(sweep, db, workers=2, limit=5, progress=False)
    assert first.ran == 5
    with Store(db) as store:
        before = {r.key: r for r in store.runs()}
    second = run_sweep(sweep, db, workers=2, progress=False)
    assert (second.skipped, second.ran) == (5, 7)
    third = run_sweep(sweep, db, workers=2, progress=False)
    assert (third.skipped, third.ran) == (12, 0)
    fourth = run_sweep(sweep, db, workers=1, retry_failed=True, progress=False)
    assert (fourth.ran, fourth.failed) == (4, 4)
    with Store(db) as store:
        after = {r.key: r for r in store.runs()}
        assert store.count() == {"ok": 8, "failed": 4}
    assert set(after) == {r.key for r in sweep.runs()}
    for key, rec in before.items():
        if rec.status == "ok":  # never run again
            assert after[key].started_at == rec.started_at


def test_a_grown_sweep_runs_only_its_new_points(tmp_path):
    db = tmp_path / "r.db"
    run_sweep(sweep_from_dict(small()), db, workers=2, progress=False)
    grown = small()
    grown["vary"]["cave.length_m"] = [100, 250, 500]  # a new point first: old runs move
    sweep = sweep_from_dict(grown)
    summary = run_sweep(sweep, db, workers=2, progress=False)
    assert (summary.skipped, summary.ran) == (12, 6)
    with Store(db) as store:
        assert [(r.key, r.index) for r in store.runs()] == [(r.key, r.index) for r in sweep.runs()]


def test_metrics_listed_are_the_ones_kept(tmp_path):
    sweep = sweep_from_dict(small(metrics=["time_s", "robots"], seeds=1))
    run_sweep(sweep, tmp_path / "a.db", workers=1, progress=False)
    with Store(tmp_path / "a.db") as store:
        assert all(set(r.metrics) == {"time_s", "robots"} for r in store.runs())
    run = sweep_from_dict(small(metrics=["time_s", "colour"])).runs()[0]
    out = execute(SEEDED, run.key, run.scenario, ["time_s", "colour"])
    assert out["status"] == "failed" and "no metric ['colour']" in out["error"]
    out = execute("sweep_runfns:not_a_dict", run.key, run.scenario, None)
    assert out["status"] == "failed" and out["error"].startswith("TypeError: ")


def test_run_function_and_options_are_checked_before_anything_runs(tmp_path):
    db = tmp_path / "r.db"
    with pytest.raises(ConfigError) as err:
        run_sweep(sweep_from_dict(small(run="no_such_module:f")), db, progress=False)
    assert err.value.field == "run"
    with pytest.raises(ConfigError) as err:
        run_sweep(sweep_from_dict(small(run="sweep_runfns:nothing")), db, progress=False)
    assert err.value.field == "run"
    for kwargs, field in [
        ({"workers": 0}, "--workers"),
        ({"backend": "mpi"}, "--backend"),
        ({"limit": -1}, "--limit"),
        ({"address": "auto"}, "--address"),
    ]:
        with pytest.raises(ConfigError) as err:
            run_sweep(sweep_from_dict(small()), db, progress=False, **kwargs)
        assert err.value.field == field
    # One database holds the runs of one run function.
    run_sweep(sweep_from_dict(small(seeds=1)), db, workers=1, limit=1, progress=False)
    with pytest.raises(ConfigError) as err:
        run_sweep(sweep_from_dict(small(run="sweep_runfns:fragile_table4")), db, progress=False)
    assert err.value.field == "run"


def test_a_file_that_is_not_a_database_is_refused(tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(ConfigError) as err:
        Store(junk)
    assert err.value.field == "results"
    with pytest.raises(ConfigError):
        Store(tmp_path / "missing.db", readonly=True)
    with pytest.raises(sqlite3.DatabaseError):
        sqlite3.connect(junk).execute("SELECT 1 FROM runs")


def test_a_run_that_kills_its_worker_is_failed_alone(tmp_path):
    sweep = sweep_from_dict(
        small(run="sweep_runfns:crashing_table4", vary={"cave.length_m": [250, 500, 1000]}, seeds=3)
    )
    summary = run_sweep(sweep, tmp_path / "r.db", workers=2, progress=False)
    with Store(tmp_path / "r.db") as store:
        records = store.runs()
    assert len(records) == 9 and summary.ran == 9
    failed = {r.params["cave.length_m"] for r in records if r.status == "failed"}
    assert failed == {500}, [(r.params, r.status) for r in records]
    assert all("worker process died" in r.error for r in records if r.status == "failed")


def test_a_run_leaves_global_random_state_alone():
    import random

    import numpy as np

    run = sweep_from_dict(small()).runs()[0]
    before = (random.getstate(), np.random.get_state()[1].copy())  # noqa: NPY002 - the point
    first = execute(SEEDED, run.key, run.scenario, None)
    again = execute(SEEDED, run.key, run.scenario, None)
    assert first["metrics"] == again["metrics"] and first["status"] == "ok"
    assert random.getstate() == before[0]
    assert np.array_equal(np.random.get_state()[1], before[1])  # noqa: NPY002
