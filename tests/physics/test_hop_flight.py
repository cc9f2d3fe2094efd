"""Flying planned hops (`physics.hop_flight`): seeded errors, mid-course correction."""

import numpy as np

from caveswarm.physics.hop_flight import HopNoise, execute_hops
from caveswarm.physics.hop_plan import plan_hops_analytic

G_MARS = 3.711
R_ROBOT = 0.15


# ------------------------------------------------------------------ execution noise


def _plan_some():
    K = 200
    rng = np.random.default_rng(1)
    start = np.column_stack([np.zeros(K), np.zeros(K), np.full(K, R_ROBOT)])
    tgt = start + np.column_stack([rng.uniform(5, 30, K), rng.uniform(-1, 1, K), np.zeros(K)])
    return plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)


def test_seeded_noise_is_reproducible():
    p = _plan_some()
    a = execute_hops(p, np.random.default_rng(42), G_MARS)
    b = execute_hops(p, np.random.default_rng(42), G_MARS)
    c = execute_hops(p, np.random.default_rng(43), G_MARS)
    assert np.array_equal(a.landing, b.landing)
    assert np.array_equal(a.propellant_kg, b.propellant_kg)
    assert not np.array_equal(a.landing, c.landing)
    assert np.all(a.miss_m > 0)


def test_mid_course_correction_reduces_miss_at_a_cost():
    p = _plan_some()
    plain = execute_hops(p, np.random.default_rng(5), G_MARS)
    mcc = execute_hops(p, np.random.default_rng(5), G_MARS, mid_course=True)
    assert np.median(mcc.miss_m) < 0.5 * np.median(plain.miss_m)
    assert np.all(mcc.dv_mcc_mps > 0) and np.all(plain.dv_mcc_mps == 0)
    assert np.mean(mcc.dv_total_mps) > np.mean(plain.dv_total_mps) - 1e-9


def test_noise_free_execution_lands_on_target():
    p = _plan_some()
    zero = HopNoise(speed_frac=0.0, pointing_rad=0.0, mcc_frac=0.0, mcc_floor_mps=0.0)
    out = execute_hops(p, np.random.default_rng(0), G_MARS, noise=zero)
    assert np.allclose(out.miss_m, 0.0, atol=1e-9)
    assert np.allclose(out.t_flight_s, p.t_flight_s)
    assert np.allclose(out.propellant_kg, p.propellant_kg)
