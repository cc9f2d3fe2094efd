"""Hop plans without a mesh (`physics.hop_plan`): costs, propellant, landing modes."""

import numpy as np
import pytest

from caveswarm.errors import ConfigError
from caveswarm.physics import SphereX
from caveswarm.physics.hop_plan import HopConfig, Infeasible, plan_hops_analytic
from caveswarm.physics.rocket import propellant_for_delta_v_kg

G_MARS = 3.711
R_ROBOT = 0.15


# ------------------------------------------------------------------ costs


def test_propellant_is_rocket_equation_and_mass_never_below_dry():
    robot = SphereX()
    K = 64
    rng = np.random.default_rng(3)
    pos = np.column_stack([np.zeros(K), np.zeros(K), np.full(K, R_ROBOT)])
    fuel = np.full(K, robot.propellant_kg)
    alive = np.ones(K, dtype=bool)
    for _ in range(200):
        step = rng.uniform(2.0, 30.0, K)
        tgt = pos + np.column_stack([step, np.zeros(K), np.zeros(K)])
        p = plan_hops_analytic(pos, tgt, G_MARS, fuel_kg=fuel, robot=robot, ceiling_z=3.0)
        ok = p.feasible & alive
        m0 = robot.dry_mass_kg + fuel
        expect = propellant_for_delta_v_kg(robot.isp_s, m0, p.dv_total_mps)
        assert np.allclose(p.propellant_kg[ok], expect[ok])
        assert np.all(p.reason[alive & ~p.feasible] == Infeasible.NOT_ENOUGH_PROPELLANT)
        fuel = np.where(ok, fuel - p.propellant_kg, fuel)
        pos = np.where(ok[:, None], tgt, pos)
        alive &= p.feasible
        assert np.all(fuel >= 0.0)
        assert np.all(robot.dry_mass_kg + fuel >= robot.dry_mass_kg)
    assert not alive.any()  # everyone ran dry eventually, and was refused, not overdrawn


def test_landing_modes():
    start = np.array([[0.0, 0.0, R_ROBOT]])
    tgt = np.array([[20.0, 0.0, R_ROBOT - 2.0]])  # downhill: lands faster than launched
    soft = plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)
    v0, vl = soft.v0_mps[0], soft.landing_speed_mps[0]
    assert vl == pytest.approx(np.sqrt(v0**2 + 2 * G_MARS * 2.0))  # energy conservation
    assert soft.dv_brake_mps[0] == pytest.approx(vl)
    assert soft.dv_total_mps[0] == pytest.approx(v0 + vl)
    assert not soft.hard_landing[0]
    passive = plan_hops_analytic(
        start, tgt, G_MARS, ceiling_z=3.0, config=HopConfig(landing="passive")
    )
    assert passive.dv_brake_mps[0] == 0.0 and passive.hard_landing[0]
    gentle = HopConfig(landing="passive", max_safe_impact_mps=50.0)
    assert not plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0, config=gentle).hard_landing[0]
    with pytest.raises(ConfigError):
        HopConfig(landing="bounce")
