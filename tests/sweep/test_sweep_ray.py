"""The Ray backend (a local cluster of 2 CPUs) gives the local pool's metrics, run for run."""

from __future__ import annotations

import pytest

from caveswarm.sweep.grid import sweep_from_dict
from caveswarm.sweep.runner import run_sweep
from caveswarm.sweep.store import Store

pytest.importorskip(
    "ray", reason='Ray is not installed (optional extra): pip install "ray>=2.9", core only'
)


def test_ray_and_local_backends_agree(tmp_path):
    sweep = sweep_from_dict(
        {
            "run": "sweep_runfns:fragile_table4",
            "base": "paper_250m",
            "seeds": [0, 7],
            "vary": {"cave.length_m": [250, 1000], "mission.resolution_mm2_per_px": [5, 50, 80]},
        }
    )
    local = run_sweep(sweep, tmp_path / "local.db", workers=2, progress=False)
    ray = run_sweep(sweep, tmp_path / "ray.db", workers=2, backend="ray", progress=False)
    assert (local.ok, local.failed) == (ray.ok, ray.failed) == (8, 4)
    with Store(tmp_path / "local.db") as a, Store(tmp_path / "ray.db") as b:
        runs_a, runs_b = a.runs(), b.runs()
    assert [r.key for r in runs_a] == [r.key for r in runs_b]
    for ra, rb in zip(runs_a, runs_b, strict=True):
        assert (ra.status, ra.metrics, ra.params, ra.seed) == (
            rb.status,
            rb.metrics,
            rb.params,
            rb.seed,
        )
        assert (ra.error or "").splitlines()[:1] == (rb.error or "").splitlines()[:1]
    # Replicates really differ, so agreement is not a coincidence of constant outputs.
    times = {r.metrics["time_s"] for r in runs_b if r.status == "ok"}
    assert len(times) == 8
