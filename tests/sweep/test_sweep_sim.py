"""The default run function, the world simulation, through the sweep: the pool's metrics are
the simulation's own, seed for seed."""

from __future__ import annotations

from caveswarm.config import Scenario
from caveswarm.sweep.grid import DEFAULT_RUN, sweep_from_dict
from caveswarm.sweep.runner import resolve_target, run_sweep
from caveswarm.sweep.store import Store

METRICS = ["time_s", "outcome", "delivered_fraction", "robots", "failed", "hops", "panoramas"]


def test_run_mission_through_the_local_pool(tmp_path):
    sweep = sweep_from_dict(
        {
            "base": {
                "file": "paper_250m",
                "team": {"n_robots": "auto"},
                "mission": {"resolution_mm2_per_px": 80.0},
            },
            "vary": {"cave.length_m": [60.0]},
            "seeds": [0, 1],
            "metrics": METRICS,
        }
    )
    assert sweep.run == DEFAULT_RUN
    summary = run_sweep(sweep, tmp_path / "sim.db", workers=2, progress=False)
    with Store(tmp_path / "sim.db") as store:
        records = store.runs()
    assert summary.failed == 0, [r.error for r in records]
    run_mission = resolve_target(DEFAULT_RUN)
    for r in records:
        direct = run_mission(Scenario.from_dict(r.scenario))
        assert r.metrics == {m: direct[m] for m in METRICS}
        assert r.metrics["robots"] >= 3 and 0.0 <= r.metrics["delivered_fraction"] <= 1.0
