"""Closed-form ballistics (`physics.ballistics`): the minimum-speed hop and the scalar formulas."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.physics.ballistics import ballistic_min_dv

G_MARS = 3.711
R_ROBOT = 0.15


# ------------------------------------------------------------------ analytic core


def test_flat_ground_range_equation_and_time_of_flight():
    R = np.array([1.0, 5.0, 30.0, 100.0])
    out = ballistic_min_dv(R, 0.0, np.inf, G_MARS)
    # Minimum-speed hop on level ground: 45 degrees, R = v^2 / g, T = 2 v sin(45) / g.
    assert np.allclose(out["angle_rad"], np.pi / 4)
    assert np.allclose(out["v0"], np.sqrt(G_MARS * R))
    assert np.allclose(out["t_flight_s"], 2 * out["v0"] * np.sin(np.pi / 4) / G_MARS)
    assert np.allclose(out["apex_m"], R / 4)
    assert np.allclose(out["dv_launch"], out["v0"])


def test_ceiling_limited_flat_hop_closed_form():
    # Apex capped at h: T = 2 sqrt(2 h / g), vx = R / T, range equation R = v^2 sin(2a) / g.
    R, h = 30.0, 2.6
    out = ballistic_min_dv(R, 0.0, h, G_MARS)
    T = 2 * np.sqrt(2 * h / G_MARS)
    assert out["t_flight_s"] == pytest.approx(T)
    assert out["apex_m"] == pytest.approx(h)
    v, a = out["v0"], out["angle_rad"]
    assert v**2 * np.sin(2 * a) / G_MARS == pytest.approx(R)
    assert v == pytest.approx(np.hypot(R / T, np.sqrt(2 * G_MARS * h)))


def test_infeasible_when_target_above_cap():
    out = ballistic_min_dv(10.0, 2.0, 1.5, G_MARS)
    assert np.isnan(out["v0"]) and np.isnan(out["t_flight_s"])


@settings(max_examples=200, deadline=None)
@given(
    R=st.floats(0.0, 60.0),
    dz=st.floats(-10.0, 10.0),
    cap=st.one_of(st.floats(0.05, 20.0), st.just(np.inf)),
    g=st.sampled_from([1.62, 3.711, 9.80665]),
)
def test_arc_hits_target_under_cap_and_is_minimal(R, dz, cap, g):
    out = ballistic_min_dv(R, dz, cap, g)
    if cap < max(dz, 0.0) - 1e-9 or (R > 0 and cap <= 0 and dz == 0):
        assert np.isnan(out["v0"])
        return
    if R < 1e-6 and abs(dz) < 1e-6:
        return
    v, a, T = float(out["v0"]), float(out["angle_rad"]), float(out["t_flight_s"])
    vx, vz = v * np.cos(a), v * np.sin(a)
    assert vx * T == pytest.approx(R, abs=1e-6)
    assert vz * T - 0.5 * g * T**2 == pytest.approx(dz, abs=1e-6)
    assert vz - g * T <= 1e-9  # lands descending (or at the apex)
    assert float(out["apex_m"]) <= cap + 1e-9
    assert float(out["apex_m"]) == pytest.approx(max(vz, 0) ** 2 / (2 * g), abs=1e-9)
    # Brute force over launch angles: no admissible arc is slower.
    if R > 0.01:
        th = np.linspace(1e-4, np.pi / 2 - 1e-4, 20001)
        denom = 2 * np.cos(th) ** 2 * (R * np.tan(th) - dz)
        ok = denom > 0
        v2 = np.where(ok, g * R**2 / np.where(ok, denom, 1), np.inf)
        vzs = np.sqrt(v2) * np.sin(th)
        tland = R / (np.sqrt(v2) * np.cos(th))
        adm = ok & (vzs**2 / (2 * g) <= cap) & (vzs - g * tland <= 0)
        if adm.any():
            assert v <= np.sqrt(v2[adm].min()) * (1 + 1e-6) + 1e-9


# ------------------------------------------------------------------ scalar formulas


def test_scalar_formulas_agree_with_each_other_and_compiled():
    from caveswarm.physics import ballistics as b

    rng = np.random.default_rng(2)
    vz = rng.uniform(0.5, 8.0, 500)
    dz = rng.uniform(-3.0, 1.0, 500)
    t = b.flight_time_s(vz, dz, G_MARS)
    # The arc is at dz when it lands, descending (or at its apex).
    np.testing.assert_allclose(b.arc_z_m(0.0, vz, t, G_MARS), np.where(
        vz**2 >= 2 * G_MARS * dz, dz, vz**2 / (2 * G_MARS)), atol=1e-12)  # fmt: skip
    assert np.all(b.arc_vz_mps(vz, t, G_MARS) <= 1e-12)
    # Fixed-time aim: launched at aim_vz, the arc is dz higher exactly T later.
    T = rng.uniform(0.2, 5.0, 500)
    np.testing.assert_allclose(b.arc_z_m(1.0, b.aim_vz_mps(dz, T, G_MARS), T, G_MARS), 1.0 + dz)
    # The kernels' compiled copies compute the same bits.
    for i in range(0, 500, 37):
        args = (float(vz[i]), float(dz[i]), G_MARS)
        assert b.flight_time_s_nb(*args) == b.flight_time_s(*args)
        assert b.arc_z_m_nb(0.3, float(vz[i]), float(t[i]), G_MARS) == b.arc_z_m(
            0.3, float(vz[i]), float(t[i]), G_MARS)  # fmt: skip
        assert b.arc_vz_mps_nb(float(vz[i]), float(t[i]), G_MARS) == b.arc_vz_mps(
            float(vz[i]), float(t[i]), G_MARS)  # fmt: skip
        assert b.aim_vz_mps_nb(float(dz[i]), float(T[i]), G_MARS) == b.aim_vz_mps(
            float(dz[i]), float(T[i]), G_MARS)  # fmt: skip


def test_arc_points_follow_the_parabola():
    from caveswarm.physics.ballistics import arc_points

    start = np.array([[1.0, 2.0, 0.15], [0.0, 0.0, 0.15]])
    v0 = np.array([[3.0, 0.0, 4.0], [0.0, -2.0, 2.0]])
    T = np.array([2.0, 1.0])
    p = arc_points(start, v0, T, G_MARS, 5)
    tau = T[:, None] * np.linspace(0, 1, 5)
    want = start[:, None] + v0[:, None] * tau[..., None]
    want[..., 2] -= 0.5 * G_MARS * tau**2
    np.testing.assert_allclose(p, want, atol=1e-12)
