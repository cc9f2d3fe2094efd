"""Cheap, real run functions for the sweep tests: the analytic Table 4 model, made slow, seeded
or fragile. Importable by worker processes (the tests put this folder on PYTHONPATH)."""

from __future__ import annotations

import time

import numpy as np

from caveswarm.config import Scenario
from caveswarm.sweep.analytic import table4_model


def seeded_table4(scenario: Scenario) -> dict[str, float | int | str]:
    """The analytic model with a per-seed spread: each imaging stop takes its turret turn plus a
    seeded settling time, so replicates differ and the same seed gives the same numbers."""
    metrics = table4_model(scenario)
    rng = np.random.default_rng(scenario.seed)
    settle_s = rng.exponential(5.0, size=int(metrics["panoramas"]))
    metrics["time_s"] = float(metrics["time_s"] + settle_s.sum())
    metrics["map_time_s"] = metrics["time_s"]
    metrics["settle_max_s"] = float(settle_s.max())
    return metrics


def slow_table4(scenario: Scenario) -> dict[str, float | int | str]:
    """`seeded_table4` taking 0.15 s of wall time, so that a sweep can be killed mid-run."""
    time.sleep(0.15)
    return seeded_table4(scenario)


def fragile_table4(scenario: Scenario) -> dict[str, float | int | str]:
    """`seeded_table4` that refuses the coarsest resolutions, as a model with a domain would."""
    res = scenario.mission.resolution_mm2_per_px
    if res > 50:
        raise ValueError(f"resolution {res} mm^2/px is outside the model's domain")
    return seeded_table4(scenario)


def not_a_dict(scenario: Scenario) -> list[float]:
    return [1.0, 2.0]


def crashing_table4(scenario: Scenario) -> dict[str, float | int | str]:
    """`seeded_table4` whose worker process dies outright on the 500 m cave (as a segfault or
    the OOM killer would end it): nothing is raised, the process is gone."""
    if scenario.cave.spec().length_m == 500:
        import os

        os._exit(3)
    return seeded_table4(scenario)


def stuck_table4(scenario: Scenario) -> dict[str, float | int | str]:
    """`seeded_table4` after a minute of wall time: a worker that is still busy when its sweep
    is killed (the orphan test)."""
    time.sleep(60.0)
    return seeded_table4(scenario)
