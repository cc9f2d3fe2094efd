"""The hop planner a World owns: memoised plans and hops queued ahead change no plan."""

from __future__ import annotations

from dataclasses import fields

import numpy as np

import caveswarm.physics.mobility as mobility_mod  # the world plans through its mobility
import caveswarm.sim.planner as planner_mod
from caveswarm.cave.passage import along_passage
from caveswarm.physics.hop_planner import plan_hops
from caveswarm.sim.world import World
from tests.sim.test_world import scenario


def test_memoised_hop_plans_equal_fresh_plans(monkeypatch):
    """The World's plan memo returns exactly what the planner returns, also across the point
    where the memo is full and dropped, for repeated and new hops in one call."""
    monkeypatch.setattr(planner_mod, "MEMO_ROWS", 5)
    w = World(scenario())
    rng = np.random.default_rng(4)
    pts = w.rest_points[rng.integers(0, len(w.rest_points), 12)]
    ends = along_passage(w.cave, pts, rng.uniform(-8.0, 8.0, 12), 0.0, w.robot.radius_m)
    fuel = np.full(12, w.robot.propellant_kg)
    for sel in (np.arange(3), np.arange(6), np.array([5, 5, 0, 11, 7, 2, 9])):
        got = w.plan_hops(pts[sel], ends[sel], fuel[sel])
        want = plan_hops(
            w.cave,
            pts[sel],
            ends[sel],
            fuel_kg=fuel[sel],
            robot=w.robot,
            g=w.g,
            config=w.hop_config,
        )
        for f in fields(want):
            np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name))
        assert len(w.planner.memo) <= 7  # bounded: dropped when full, then refilled by one call


def test_hops_planned_ahead_join_the_next_batch_and_change_no_plan(monkeypatch):
    """`plan_ahead` queues hops; the next call with a hop the memo lacks plans them in the
    same batch (one planner call), and every plan equals the planner's own."""
    calls = []
    monkeypatch.setattr(mobility_mod, "plan_hops", lambda *a, **k: calls.append(len(a[1])) or
                        plan_hops(*a, **k))  # fmt: skip
    w = World(scenario())
    rng = np.random.default_rng(5)
    pts = w.rest_points[rng.integers(0, len(w.rest_points), 9)]
    ends = along_passage(w.cave, pts, rng.uniform(-8.0, 8.0, 9), 0.0, w.robot.radius_m)
    fuel = np.full(9, w.robot.propellant_kg)
    w.planner.plan_ahead(pts[:6], ends[:6], fuel[:6])
    assert calls == []  # queued, not planned
    w.plan_hops(pts[6:], ends[6:], fuel[6:])
    assert calls == [9]  # the 3 asked and the 6 queued, in one batch
    got = w.plan_hops(pts, ends, fuel)  # all known now
    assert calls == [9]
    want = plan_hops(w.cave, pts, ends, fuel_kg=fuel, robot=w.robot, g=w.g, config=w.hop_config)
    for f in fields(want):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name))
