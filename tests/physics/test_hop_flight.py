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


# ------------------------------------------------------------------ the compiled flight


def _perturb_numpy(v, n, frac, angle):
    """Launch velocities v (K, 3) with a relative speed error (normal n[:, 0]) and a pointing
    error about two axes perpendicular to v (normals n[:, 1], n[:, 2])."""
    speed = np.linalg.norm(v, axis=1)
    safe = np.where(speed > 0, speed, 1.0)
    d = np.where((speed > 0)[:, None], v / safe[:, None], [0.0, 0.0, 1.0])
    helper = np.where((np.abs(d[:, 2]) < 0.9)[:, None], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(d, e1)
    mag = speed * (1.0 + frac * n[:, 0])
    return d * mag[:, None] + (e1 * n[:, 1:2] + e2 * n[:, 2:3]) * (speed * angle)[:, None]


def _fly_numpy(start, target, v0, t_plan, launch_noise, mcc_noise, g, noise, mid_course, at):
    """`_fly` as array expressions: ballistic flight to the target height, with the optional
    fixed-time correction at `at` of the planned time."""
    v_act = _perturb_numpy(v0, launch_noise, noise.speed_frac, noise.pointing_rad)
    p, v, t0 = start, v_act, np.zeros(len(start))
    dv_mcc = np.zeros(len(start))
    if mid_course:
        t0 = at * t_plan
        p = start + v_act * t0[:, None]
        p[:, 2] -= 0.5 * g * t0**2
        T = np.maximum(t_plan - t0, 1e-9)
        v_req = (target - p) / T[:, None]
        v_req[:, 2] += 0.5 * g * T
        v_now = v_act - np.outer(g * t0, [0.0, 0.0, 1.0])
        dv_mcc = np.linalg.norm(v_req - v_now, axis=1)
        sig = noise.mcc_frac * dv_mcc + noise.mcc_floor_mps
        v = v_req + mcc_noise * (sig / np.sqrt(3.0))[:, None]
    dz = target[:, 2] - p[:, 2]
    t = (v[:, 2] + np.sqrt(np.maximum(v[:, 2] ** 2 - 2.0 * g * dz, 0.0))) / g
    land = p + v * t[:, None]
    land[:, 2] -= 0.5 * g * t**2
    v_end = v.copy()
    v_end[:, 2] -= g * t
    return land, v_end, v_act, dv_mcc, t0 + t


def test_fly_kernel_matches_numpy():
    from caveswarm.physics.hop_flight import _fly

    p = _plan_some()
    K = len(p.start)
    rng = np.random.default_rng(11)
    v0 = p.v0_vec.copy()
    v0[:2] = [[0.0, 0.0, 3.0], [0.0, 0.0, 0.0]]  # straight up (the other helper axis); at rest
    launch, mcc = rng.standard_normal((2, K, 3))
    noise = HopNoise(speed_frac=0.05, pointing_rad=0.05, mcc_frac=0.1, mcc_floor_mps=0.02)
    for mid_course in (False, True):
        n = (noise.speed_frac, noise.pointing_rad, noise.mcc_frac, noise.mcc_floor_mps)
        got = _fly(p.start, p.target, v0, p.t_flight_s, launch, mcc, G_MARS, *n, mid_course, 0.4)
        want = _fly_numpy(
            p.start, p.target, v0, p.t_flight_s, launch, mcc, G_MARS, noise, mid_course, 0.4
        )
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11)
