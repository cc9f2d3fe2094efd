import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.physics import (
    G0_MPS2,
    MassBudget,
    SphereX,
    delta_v_mps,
    get_propellant,
    gravity_mps2,
    hover_time_s,
    load_propellants,
    propellant_for_delta_v_kg,
    propellant_for_hover_kg,
)


def test_gravity_presets_and_custom():
    assert gravity_mps2("mars") == 3.711
    assert gravity_mps2("Moon") == 1.62
    assert gravity_mps2("earth") == G0_MPS2 == 9.80665
    assert gravity_mps2(1.35) == 1.35
    with pytest.raises(ConfigError, match="body"):
        gravity_mps2("venus")
    with pytest.raises(ConfigError):
        gravity_mps2(-1.0)


def test_table1_budget_sums_to_3kg_and_is_configurable():
    b = MassBudget()
    assert b.total_kg == pytest.approx(3.0)
    assert MassBudget(payload_kg=0.5).total_kg == pytest.approx(2.5)
    r = SphereX()
    assert r.wet_mass_kg == pytest.approx(3.0)
    assert r.dry_mass_kg == pytest.approx(2.5)


def test_propellant_load_must_fit_propulsion_budget():
    with pytest.raises(ConfigError, match="propellant_kg"):
        SphereX(propellant_kg=0.6)  # 0.8 kg subsystem minus 0.3 kg hardware
    SphereX(propellant_kg=0.6, budget=MassBudget(propulsion_hardware_kg=0.2))
    with pytest.raises(ConfigError, match="propulsion_hardware_kg"):
        MassBudget(propulsion_hardware_kg=0.9)
    with pytest.raises(ConfigError, match="propellant"):
        SphereX(propellant="unobtainium")


def test_catalogue_has_both_tables_and_default():
    table = load_propellants()
    assert len(table) == 10
    k = get_propellant("Kerosene / H2O2")
    assert (k.isp_s, k.paper_flight_time_s, k.kind, k.oxidiser) == (
        333,
        400,
        "bipropellant",
        "H2O2",
    )
    assert get_propellant("CDT(80)").isp_s == 325
    assert {p.kind for p in table.values()} == {"solid", "bipropellant", "monopropellant"}
    assert SphereX().isp_s == 333


@given(
    isp=st.floats(150, 450),
    m0=st.floats(0.5, 10),
    frac=st.floats(0.0, 0.9),
)
def test_rocket_equation_round_trip(isp, m0, frac):
    mp = frac * m0
    dv = delta_v_mps(isp, m0, mp)
    assert float(propellant_for_delta_v_kg(isp, m0, dv)) == pytest.approx(mp, abs=1e-9)
    assert float(dv) == pytest.approx(isp * G0_MPS2 * math.log(m0 / (m0 - mp)), rel=1e-12)
    # Propellant for a large delta-v still leaves positive mass (float limits aside).
    assert float(propellant_for_delta_v_kg(isp, m0, 5000.0)) < m0


def test_hover_time_matches_facts_formula():
    # FACTS.md: t = (Isp g0 / g) ln(m0 / (m0 - mp)); 1.13 kg gives ~400 s for Isp 333 on Mars.
    t = hover_time_s(333, 3.0, 1.13, 3.711)
    assert float(t) == pytest.approx(333 * 9.80665 / 3.711 * math.log(3.0 / 1.87))
    assert 400 < float(t) < 420
    assert float(propellant_for_hover_kg(333, 3.0, t, 3.711)) == pytest.approx(1.13)
    arr = hover_time_s(np.array([280, 333]), 3.0, 0.5, 3.711)
    assert arr.shape == (2,) and arr[1] > arr[0]
