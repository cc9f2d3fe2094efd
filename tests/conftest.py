"""Shared fixtures: caves are costly to build, so each distinct one is built once per session."""

from __future__ import annotations

import functools

import pytest

from caveswarm.cave import Cave, generate, preset


@functools.lru_cache(maxsize=16)
def cached_cave(name: str = "paper", seed: int = 0, **overrides) -> Cave:
    """A cave built once per (preset, seed, overrides) for the whole test session."""
    return generate(preset(name, **overrides), seed)


@pytest.fixture(scope="session")
def paper_cave() -> Cave:
    """The straight 4 m x 3 m paper tube, 250 m long."""
    return cached_cave("paper", 0, length_m=250.0)


@pytest.fixture(scope="session")
def rich_cave() -> Cave:
    """A sinuous, rough, branched paper-sized cave with rubble: every generator feature on."""
    return cached_cave(
        "paper",
        3,
        length_m=300.0,
        sinuosity=1.15,
        min_bend_radius_m=12.0,
        meander_wavelength_m=80.0,
        roughness_amp_m=0.1,
        n_branches=2,
        branch_length_m=60.0,
        boulders_per_100m=8.0,
        grade=-0.02,
    )


def pytest_collection_modifyitems(config, items):
    """Slow tests first, the rest in their usual order. The suite runs on one worker per core
    (pytest-xdist, one test handed out at a time: pyproject.toml), so the few minute-long tests
    start at once on free workers and the many short ones fill in behind them, instead of one
    long test starting last and running alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
