"""Skylight shafts (`physics.skylight`): descent and ascent costs."""

import numpy as np
import pytest

from caveswarm.physics import SphereX
from caveswarm.physics.skylight import skylight_ascent, skylight_descent

G_MARS = 3.711


# ------------------------------------------------------------------ skylight


def test_skylight_costs():
    H = 20.0
    hover = skylight_descent(H, G_MARS, mode="hover", speed_mps=2.0)
    assert float(hover["t_s"]) == pytest.approx(10.0)
    assert float(hover["dv_mps"]) == pytest.approx(G_MARS * 10.0)
    drop = skylight_descent(H, G_MARS)
    assert float(drop["dv_mps"]) > np.sqrt(2 * G_MARS * H)  # braking at finite thrust
    assert float(drop["dv_mps"]) < float(hover["dv_mps"])
    big = SphereX(thrust_n=1e6)
    assert float(skylight_descent(H, G_MARS, robot=big)["dv_mps"]) == pytest.approx(
        np.sqrt(2 * G_MARS * H), rel=1e-3
    )
    up = skylight_ascent(H, G_MARS)
    assert float(up["dv_mps"]) > np.sqrt(2 * G_MARS * H) and bool(up["feasible"])
    assert float(skylight_ascent(H, G_MARS, robot=big)["dv_mps"]) == pytest.approx(
        np.sqrt(2 * G_MARS * H), rel=1e-3
    )
    weak = SphereX(thrust_n=20.0)  # thrust below weight on Earth (3 kg * 9.81 = 29 N)
    assert not bool(skylight_ascent(H, 9.80665, robot=weak)["feasible"])
    assert not bool(skylight_descent(500.0, G_MARS, fuel_kg=0.01)["feasible"])
