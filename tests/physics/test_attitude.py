import numpy as np
import pytest

from caveswarm.physics.attitude import (
    AttitudeParams,
    settling_time_s,
    simulate_attitude,
    slew_time_s,
    thrust_slew_time_s,
)

E_DES = np.array([0.27, 0.25, 0.07])  # paper's test case (Figure 7)


@pytest.fixture(scope="module")
def stable():
    return simulate_attitude(E_DES, t_end_s=8.0)


def test_pd_wheel_sign_settles_within_5s(stable):
    ts = settling_time_s(stable["t_s"], stable["e_rad"], E_DES, tol_rad=0.005)
    assert ts[0] < 5.0
    assert np.allclose(stable["e_rad"][-1, 0], E_DES, atol=1e-3)
    assert np.abs(stable["w_radps"][-1]).max() < 1e-3
    # FACTS.md: peak torque about 13 mN m, within the wheel limit.
    assert 0.010 < np.abs(stable["tau_nm"]).max() <= AttitudeParams().wheel_torque_max_nm


def test_printed_sign_applied_to_body_diverges():
    r = simulate_attitude(E_DES, t_end_s=8.0, sign="body")
    err = np.abs(r["e_rad"][-1, 0] - E_DES).max()
    assert err > 1.0  # moved away from the target instead of converging
    assert np.isinf(settling_time_s(r["t_s"], r["e_rad"], E_DES)[0])


def test_wheel_limits_respected(stable):
    p = AttitudeParams(wheel_torque_max_nm=0.005)
    r = simulate_attitude(E_DES, t_end_s=2.0, params=p)
    assert np.abs(r["tau_nm"]).max() <= 0.005 + 1e-12
    assert np.abs(r["h_nms"]).max() <= p.wheel_momentum_max_nms + 1e-12


def test_vectorised_over_robots_matches_single(stable):
    r = simulate_attitude(np.vstack([E_DES, -E_DES]), t_end_s=8.0)
    assert np.allclose(r["e_rad"][:, 0], stable["e_rad"][:, 0])
    assert np.allclose(r["e_rad"][-1, 1], -E_DES, atol=1e-3)


def test_slew_time_closed_forms():
    p = AttitudeParams()
    th = 0.5
    assert float(slew_time_s(th, p)) == pytest.approx(
        2 * np.sqrt(th * p.inertia_kg_m2 / p.wheel_torque_max_nm)
    )
    small_wheel = AttitudeParams(wheel_inertia_kg_m2=1e-6)  # momentum-limited: coast phase
    h = small_wheel.wheel_momentum_max_nms
    assert float(slew_time_s(3.0, small_wheel)) == pytest.approx(
        3.0 * 0.012 / h + h / small_wheel.wheel_torque_max_nm
    )
    # Vertical launch needs no slew; a 45 degree launch needs a 45 degree slew.
    t = thrust_slew_time_s([[0, 0, 5.0], [3.0, 0, 3.0]])
    assert t[0] == 0.0 and t[1] == pytest.approx(float(slew_time_s(np.pi / 4)))
