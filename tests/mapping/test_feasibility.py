"""Table 4 models: robots (eq. 7), camera range (eq. 6), paper_fit and eq9_literal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from caveswarm.errors import ConfigError
from caveswarm.mapping import feasibility as fz
from caveswarm.mapping.feasibility import (
    MODELS,
    PAPER_MAP_TIME_MIN,
    MapTimeModel,
    hops_eq8,
    register_model,
    robots_needed,
    table4,
)

G_MARS = 3.711


def test_robots_eq7_rounded_up() -> None:
    assert robots_needed([250, 500, 1000, 2000]).tolist() == [11, 19, 36, 69]
    # An exact multiple of the 30 m range needs no extra relay.
    assert robots_needed([30, 300, 5000]).tolist() == [3, 12, 169]


def test_paper_fit_within_1p2_min_of_all_24_cells() -> None:
    tab = table4(models=("paper_fit",))
    diff = tab.diff_min("paper_fit")
    assert tab.n_paper_cells == 24
    assert np.all(np.abs(diff) <= 1.2)
    assert tab.fit_within_tolerance("paper_fit")
    # The worst cell is the probable slip of FACTS.md: 50 mm^2/px at 2 km (239.9 vs 241).
    assert tab.max_abs_diff_min("paper_fit") == pytest.approx(1.10, abs=0.01)
    assert diff[4, 3] == pytest.approx(239.9 - 241.0, abs=0.05)
    # 22 of 24 cells are exact after rounding.
    rounded = np.round(tab.map_time_min["paper_fit"]) == PAPER_MAP_TIME_MIN
    assert rounded.sum() == 22


def test_paper_fit_hand_cell() -> None:
    # 1 km at 5 mm^2/px: 1.10 (1000/30 + 2) + 1.003 * 1030 / (2 * 1.958681) = 302.59 min.
    t = table4([1000.0], [5.0], models=("paper_fit",)).map_time_min["paper_fit"][0, 0]
    assert t == pytest.approx(1.10 * (1000 / 30 + 2) + 1.003 * 1030 / (2 * 1.9586814), rel=1e-6)
    assert t == pytest.approx(302.59, abs=0.01)


def test_eq9_literal_hand_cell() -> None:
    # Both hops are apex-limited in the 3 m tube (apex 2.6 m): t = 2 sqrt(2 h / g) = 2.3673 s.
    # (A free 45 deg hop of 30 m would rise 7.5 m; of 2R = 3.92 m, 0.98 m < 2.6 m: not capped.)
    t1 = 2.0 * math.sqrt(2.0 * 2.6 / G_MARS)
    assert t1 == pytest.approx(2.3674, abs=1e-4)
    r = 1.9586814
    t2 = 2.0 * math.sqrt(2.0 * (2 * r / 4.0) / G_MARS)  # free 45 deg arc, apex = range / 4
    d = 1000.0
    hops = d / 30 + d / (2 * r)
    expect = (d / 30) * t1 / 60 + d / (2 * r) * (t2 / 60 + 1.0) + hops
    got = table4([d], [5.0], models=("eq9_literal",)).map_time_min["eq9_literal"][0, 0]
    assert got == pytest.approx(expect, rel=1e-7)
    assert float(hops_eq8(d, r)) == pytest.approx(hops)
    # FACTS.md: eq. 9 read literally is about 1.8 times the table.
    assert got / 303.0 == pytest.approx(1.82, abs=0.02)


def test_eq9_literal_hop_times_come_from_the_hop_physics(monkeypatch: pytest.MonkeyPatch) -> None:
    import caveswarm.physics.ballistics as hop

    calls = []

    def fake(range_m, dz_m, max_apex_m, g):  # type: ignore[no-untyped-def]
        calls.append(np.asarray(range_m).copy())
        return {"t_flight_s": np.full(np.shape(range_m), 60.0)}

    monkeypatch.setattr(hop, "ballistic_min_dv", fake)
    got = table4([300.0], [5.0], models=("eq9_literal",)).map_time_min["eq9_literal"][0, 0]
    stops = 300.0 / (2 * 1.9586814)
    assert got == pytest.approx(10 * 1.0 + stops * 2.0 + (10 + stops), rel=1e-6)
    assert calls  # the physics was asked


def test_vectorised_grid_of_1000_cells() -> None:
    d = np.linspace(100.0, 5000.0, 40)
    r = np.linspace(2.0, 100.0, 25)
    tab = table4(d, r, models=("paper_fit", "eq9_literal"))
    for name in ("paper_fit", "eq9_literal"):
        t = tab.map_time_min[name]
        assert t.shape == (25, 40) and np.all(np.isfinite(t))
        # Longer caves take longer; coarser resolutions take less time.
        assert np.all(np.diff(t, axis=1) > 0) and np.all(np.diff(t, axis=0) < 0)
    assert np.isnan(tab.paper_map_time_min).sum() == 1000 - tab.n_paper_cells


def test_cells_outside_the_paper_are_blank() -> None:
    tab = table4([250.0, 5000.0], [5.0, 7.0])
    assert tab.paper_map_time_min[0, 0] == 83.0
    assert np.isnan(tab.paper_map_time_min[0, 1]) and np.isnan(tab.paper_map_time_min[1, 0])
    assert np.isnan(tab.paper_robots[1]) and tab.robots[1] == 169


def test_simulated_slot(monkeypatch: pytest.MonkeyPatch) -> None:
    assert not MODELS["simulated"].available
    tab = table4([1000.0], [5.0], models=("simulated",))
    assert np.isnan(tab.map_time_min["simulated"]).all()
    monkeypatch.setitem(fz.MODELS, "simulated", MODELS["simulated"])
    register_model(
        MapTimeModel("simulated", "sim", "test", ("test",), lambda d, r, s: d * 0 + r * 0 + 42.0)
    )
    tab = table4([1000.0], [5.0], models=("simulated",))
    assert tab.map_time_min["simulated"][0, 0] == 42.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"lengths_m": [-1.0]}, "lengths_m"),
        ({"res_mm2_per_px": [0.0]}, "resolutions"),
        ({"models": ("nope",)}, "model"),
    ],
)
def test_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        table4(**kwargs)
    assert err.value.field == field
