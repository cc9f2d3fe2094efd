"""Mobility modes: the default is today's hop bit for bit; passive and bouncing landings keep
the impact under the safe speed, never create energy or spend negative propellant, and are
deterministic; a mission runs in each mode."""

from __future__ import annotations

import typing

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.cave import generate, preset
from caveswarm.config import Scenario, TeamSection
from caveswarm.errors import ConfigError
from caveswarm.missions import run_mission
from caveswarm.physics.body import SphereX
from caveswarm.physics.hop_flight import execute_hops
from caveswarm.physics.hop_plan import HopConfig, rest_position
from caveswarm.physics.hop_planner import plan_hops
from caveswarm.physics.mobility import (
    MOBILITY,
    ROLLING_RESISTANCE,
    SAFE_IMPACT_MPS,
    bounce_flat,
    get_mobility,
    roll_on_floor,
    rolling_ratio,
)

G = 3.711
ROBOT = SphereX()


@pytest.fixture(scope="module")
def cave():
    return generate(preset("paper", length_m=60.0), 0)


def _moves(cave, x0, dist, y=0.0):
    x0 = np.asarray(x0, float)
    a = rest_position(cave, np.column_stack([x0, np.full(len(x0), y)]))
    b = rest_position(cave, np.column_stack([x0 + dist, np.full(len(x0), y)]))
    return a, b


def test_scenario_field_names_every_mode_and_defaults_to_today():
    allowed = typing.get_args(TeamSection.model_fields["mobility"].annotation)
    assert set(allowed) == set(MOBILITY)
    assert TeamSection().mobility == "propulsive"
    assert MOBILITY["propulsive"].hop_config == HopConfig()
    with pytest.raises(ConfigError, match="team.mobility"):
        Scenario.from_dict({"team": {"mobility": "teleport"}})
    with pytest.raises(ConfigError, match="team.mobility"):
        get_mobility("teleport")


def test_propulsive_mode_is_the_hop_planner_bit_for_bit(cave):
    a, b = _moves(cave, [5.0, 12.0, 20.0, 30.0], np.array([1.0, 4.0, 12.0, 25.0]))
    fuel = np.full(4, 0.5)
    m = MOBILITY["propulsive"]
    mine = m.plan(cave, a, b, fuel_kg=fuel, robot=ROBOT, g=G)
    ref = plan_hops(cave, a, b, fuel_kg=fuel, robot=ROBOT, g=G, config=HopConfig())
    assert mine.packed().tobytes() == ref.packed().tobytes()
    out = m.execute(
        mine, np.random.default_rng(3), G, fuel_kg=fuel, robot=ROBOT, mid_course=True, cave=cave
    )
    want = execute_hops(
        ref, np.random.default_rng(3), G, fuel_kg=fuel, robot=ROBOT, mid_course=True
    )
    for name in ("landing", "t_flight_s", "propellant_kg", "dv_total_mps", "miss_m"):
        assert getattr(out, name).tobytes() == getattr(want, name).tobytes()


@settings(max_examples=25, deadline=None)
@given(dist=st.floats(0.3, 28.0), x0=st.floats(2.0, 25.0), seed=st.integers(0, 2**32 - 1))
def test_passive_and_bounce_land_under_the_impact_limit_and_cost_less(cave, dist, x0, seed):
    a, b = _moves(cave, [x0], dist)
    fuel = np.array([0.5])
    base = MOBILITY["propulsive"].plan(cave, a, b, fuel_kg=fuel, robot=ROBOT, g=G)
    for name in ("passive", "bounce"):
        m = MOBILITY[name]
        plan = m.plan(cave, a, b, fuel_kg=fuel, robot=ROBOT, g=G)
        assert plan.feasible.tolist() == base.feasible.tolist()
        if not plan.feasible[0]:
            continue
        assert plan.propellant_kg[0] <= base.propellant_kg[0] + 1e-15
        assert plan.propellant_kg[0] >= 0.0
        out = m.execute(
            plan,
            np.random.default_rng(seed),
            G,
            fuel_kg=fuel,
            robot=ROBOT,
            mid_course=True,
            cave=cave,
        )
        assert not out.hard_landing.any()
        impact = np.minimum(out.landing_speed_mps, m.hop_config.touchdown_speed_mps)
        assert (impact <= SAFE_IMPACT_MPS + 1e-12).all()
        assert (out.propellant_kg >= 0.0).all() and (out.dv_brake_mps >= 0.0).all()
        np.testing.assert_allclose(
            out.dv_brake_mps, np.maximum(out.landing_speed_mps - SAFE_IMPACT_MPS, 0.0)
        )
        again = m.execute(
            plan,
            np.random.default_rng(seed),
            G,
            fuel_kg=fuel,
            robot=ROBOT,
            mid_course=True,
            cave=cave,
        )
        assert again.landing.tobytes() == out.landing.tobytes()
        # A bounce ends where it was planned to, to within the landing error.
        assert out.miss_m[0] < 0.5 + 0.1 * dist


@given(vt=st.floats(0.0, 5.0), vn=st.floats(0.0, 5.0), e_n=st.floats(0.0, 0.9))
def test_impact_and_roll_never_create_energy(vt, vn, e_n):
    k = rolling_ratio(ROBOT)
    dist, t, v_roll = bounce_flat(vt, vn, G, k, e_n=e_n)
    before = 0.5 * (vt**2 + vn**2)  # per unit mass, just before impact
    after = 0.5 * (1.0 + k) * v_roll**2 + 0.5 * (e_n * vn) ** 2
    assert after <= before + 1e-12
    # On the level, the rolling energy is all spent on rolling resistance over the roll.
    roll = dist - v_roll * 2 * e_n * vn / (G * (1 - e_n))
    assert G * ROLLING_RESISTANCE * roll == pytest.approx(0.5 * (1 + k) * v_roll**2, abs=1e-12)
    assert t >= 0.0


def test_roll_on_the_real_floor_matches_the_closed_form_on_the_level(cave):
    a, _ = _moves(cave, [10.0, 20.0, 30.0], 0.0)
    vt, vn = np.array([0.5, 1.0, 1.5]), np.array([1.0, 1.0, 0.5])
    heading = np.tile([1.0, 0.0], (3, 1))
    roll = roll_on_floor(cave, a, heading, vt, vn, G, ROBOT)
    flat, t_flat, _ = bounce_flat(vt, vn, G, rolling_ratio(ROBOT))
    np.testing.assert_allclose(roll.distance_m, flat, atol=0.02)
    np.testing.assert_allclose(roll.t_s, t_flat, rtol=0.05)
    assert (roll.hit_speed_mps == 0).all()
    np.testing.assert_allclose(roll.rest[:, 0] - a[:, 0], roll.distance_m, atol=1e-9)


def test_a_roll_into_the_wall_stops_there_and_reports_the_hit(cave):
    a, _ = _moves(cave, [20.0], 0.0)
    roll = roll_on_floor(
        cave, a, np.array([[0.0, 1.0]]), np.array([5.0]), np.array([0.0]), G, ROBOT
    )
    half = 0.5 * cave.spec.width_m
    assert roll.distance_m[0] < half
    assert roll.hit_speed_mps[0] > 0.0
    assert np.isfinite(cave.floor_z(roll.rest[:, :2])).all()


def _mission(mobility: str) -> dict:
    s = Scenario.load("paper_250m").with_overrides(
        {
            "cave.length_m": 60.0,
            "team.n_robots": 4,
            "mission.resolution_mm2_per_px": 30.0,
            "mission.time_limit_s": 4 * 3600.0,
            "team.mobility": mobility,
        }
    )
    return run_mission(s)


@pytest.mark.parametrize("mobility", sorted(MOBILITY))
def test_a_mission_runs_in_each_mode(mobility):
    m = _mission(mobility)
    assert m["panoramas"] > 0 and m["delivered_fraction"] > 0.0
    assert m["robots_short_of_fuel"] == 0 and m["fuel_used_kg"] > 0.0
    if mobility != "propulsive":
        assert m["hard_landings"] == 0
