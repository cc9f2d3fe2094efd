"""Routes and resting places: where a robot is sent must be a place it can land."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.cave import generate
from caveswarm.cave.spec import preset
from caveswarm.physics.body import SphereX, gravity_mps2
from caveswarm.physics.hop_planner import plan_hops
from caveswarm.sim.routes import resting_point, route

R = 0.15


@pytest.fixture(scope="module")
def rubble_cave():
    """A short terrestrial tube strewn with boulders, some of them on the centreline."""
    spec = preset(
        "earth_analogue",
        length_m=80.0,
        n_branches=0,
        boulders_per_100m=30.0,
        boulder_radius_max_m=0.8,
    )
    return generate(spec, 1)


def _on_boulder_flanks(cave) -> np.ndarray:
    """Stations where a robot put on the centreline floor would overlap rock."""
    st = np.arange(2.0, 78.0, 0.25)
    pts = cave.floor_point(st, 0, 0.0)
    pts[:, 2] += R
    ok = np.isfinite(pts[:, 2])
    need = R - 0.03
    bad = np.zeros(st.size, bool)
    bad[ok] = cave.clearance(pts[ok], upto=need) < need - 1e-9
    return st[bad]


def test_resting_points_beside_boulders_are_landings(rubble_cave):
    """On the Moon's branch a boulder on the centreline made every route's waypoint there a
    refused landing (TARGET_NOT_ON_FLOOR), and relays and mappers never got past it."""
    cave = rubble_cave
    stations = _on_boulder_flanks(cave)
    assert stations.size >= 3  # the fixture must hold the case
    robot = SphereX()
    targets = np.array([resting_point(cave, 0, float(s), 0.0, R) for s in stations])
    starts = np.array([resting_point(cave, 0, float(s) - 4.0, 0.0, R) for s in stations])
    plan = plan_hops(
        cave, starts, targets, fuel_kg=0.5, robot=robot, g=gravity_mps2(cave.spec.body)
    )
    names = plan.reason_names()
    assert "TARGET_NOT_ON_FLOOR" not in names, list(zip(stations, names, strict=True))


def test_routes_past_boulders_are_flyable(rubble_cave):
    cave = rubble_cave
    start = resting_point(cave, 0, 1.0, 0.0, R)
    goal = resting_point(cave, 0, 77.0, 0.0, R)
    legs = route(cave, start, goal, 10.0, R)
    starts = np.vstack([start, legs[:-1]])
    plan = plan_hops(
        cave, starts, legs, fuel_kg=0.5, robot=SphereX(), g=gravity_mps2(cave.spec.body)
    )
    assert "TARGET_NOT_ON_FLOOR" not in plan.reason_names()
