"""Relay chains: eq. 7 on straight tubes, more robots where the cave bends, valid chains."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.radio.relays import eq7_robots, plan_relays


def open_tube(length_m: float, step_m: float = 0.5, shaft_m: float = 10.0) -> SimpleNamespace:
    """A straight passage in open space: only the fields the planner reads."""
    s = np.append(np.arange(-3.0, length_m, step_m), length_m)
    floor = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    passage = SimpleNamespace(station_m=s, floor=floor, parent=None, junction_station_m=None)
    return SimpleNamespace(
        passages=[passage],
        base1=np.array([0.0, 0.0, 0.15]),
        base0=np.array([0.0, 2.0, shaft_m]),
        spec=SimpleNamespace(length_m=length_m, robot_radius_m=0.15),
        occluded=lambda a, b: np.zeros(np.asarray(a).reshape(-1, 3).shape[0], bool),
    )


def test_eq7_values_from_the_paper():
    assert [eq7_robots(d) for d in (250.0, 500.0, 1000.0, 2000.0)] == [11, 19, 36, 69]


@settings(max_examples=40, deadline=None)
@given(length_cm=st.integers(1_000, 100_000), range_m=st.integers(5, 100))
def test_open_straight_tube_gives_eq7(length_cm, range_m):
    d = length_cm / 100.0
    cave = open_tube(d, shaft_m=min(10.0, 0.9 * range_m))
    plan = plan_relays(cave, range_m=float(range_m))
    assert plan.n_robots == math.ceil(d / range_m) + 2
    assert plan.complete and plan.shaft_relays == 0
    hops = plan.hop_lengths_m(cave.base1, cave.base0)
    assert hops.max() <= range_m * (1 + 1e-9)
    assert plan.station_m[-1] == pytest.approx(d)


@pytest.mark.parametrize("length_m", [250.0, 500.0, 1000.0, 2000.0, 300.0])
def test_straight_paper_tube_gives_eq7_exactly(length_m):
    from caveswarm.cave import generate, preset

    cave = generate(preset("paper", length_m=length_m, sinuosity=1.0, n_branches=0), seed=1)
    plan = plan_relays(cave)
    assert plan.n_robots == eq7_robots(length_m) == math.ceil(length_m / 30.0) + 2
    assert plan.n_robots == {250.0: 11, 500.0: 19, 1000.0: 36, 2000.0: 69, 300.0: 12}[length_m]
    assert np.allclose(plan.station_m[:-1], 30.0 * np.arange(1, plan.n_relays))


def _check_chain(cave, plan) -> None:
    pts = np.vstack([plan.positions_m, cave.base1[None], cave.base0[None]])
    k = plan.n_relays
    prev = np.where(plan.links_to >= 0, plan.links_to, k - 1 - plan.links_to)
    d = np.linalg.norm(plan.positions_m - pts[prev], axis=1)
    assert d.max() <= plan.range_m * (1 + 1e-9)
    assert not cave.occluded(plan.positions_m, pts[prev]).any()
    assert not cave.occluded(pts[prev], plan.positions_m).any()
    assert cave.contains(plan.positions_m).all()


def test_sinuous_cave_needs_more_robots(sinuous_cave):
    plan = plan_relays(sinuous_cave)
    assert plan.complete
    assert plan.n_robots > plan.eq7
    _check_chain(sinuous_cave, plan)
    # every relay hears one placed before it, so the whole chain reaches Base 0
    assert all(plan.links_to[i] < i for i in range(plan.n_relays))


@pytest.fixture(scope="module")
def branched_cave():
    from caveswarm.cave import generate, preset

    return generate(
        preset("earth_analogue", length_m=300.0, n_branches=2, branch_length_m=60.0), seed=5
    )


def test_branched_cave_chain_reaches_every_passage_end(branched_cave):
    cave = branched_cave
    plan = plan_relays(cave)
    assert plan.complete
    _check_chain(cave, plan)
    for p, ps in enumerate(cave.passages):
        on = plan.passage == p
        assert on.any() and plan.station_m[on].max() == pytest.approx(ps.station_m[-1], abs=1e-6)


def test_deep_shaft_gets_relays():
    cave = open_tube(100.0, shaft_m=70.0)
    plan = plan_relays(cave)
    assert plan.shaft_relays == 2
    assert plan.n_robots == eq7_robots(100.0) + 2
    assert (plan.links_to[: plan.shaft_relays] == [-2, 0]).all()


def test_shorter_range_needs_more_robots():
    cave = open_tube(200.0, shaft_m=5.0)
    assert plan_relays(cave, range_m=10.0).n_robots == 22
    assert plan_relays(cave, range_m=30.0).n_robots == 9
    with pytest.raises(ConfigError):
        plan_relays(cave, range_m=0.0)


def test_branches_reuse_the_parent_chain_exactly(branched_cave, monkeypatch):
    # a branch starts from the parent's relays instead of walking again from Base 1: the plan
    # must be the same as walking every path from Base 1 and merging equal relays
    from caveswarm.radio import relays

    fast = plan_relays(branched_cave)
    monkeypatch.setattr(relays, "_shared_start", lambda *args: 0)
    slow = plan_relays(branched_cave)
    assert np.array_equal(fast.positions_m, slow.positions_m)
    assert np.array_equal(fast.links_to, slow.links_to)
