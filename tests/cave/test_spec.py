"""Bad specs raise ConfigError naming the field, the value and the allowed range."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from caveswarm.cave import CaveSpec, preset
from caveswarm.errors import ConfigError


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("length_m", -1.0),
        ("length_m", float("nan")),
        ("width_m", 0.2),
        ("height_m", 0.1),
        ("sinuosity", 0.9),
        ("skylight_depth_m", 1.0),
        ("n_branches", 2.5),
        ("body", "venus"),
        ("boulder_radius_max_m", 0.01),
        ("ring_vertices", 3),
        ("grade", 1.0),
        ("width_m", "wide"),
    ],
)
def test_bad_field_is_named(field, value):
    with pytest.raises(ConfigError) as err:
        preset("paper", **{field: value})
    assert err.value.field == f"cave.{field}"
    assert repr(value) in str(err.value) or str(value) in str(err.value)


def test_unknown_field_and_preset():
    with pytest.raises(ConfigError, match="cave.colour"):
        CaveSpec.from_dict({"colour": "red"})
    with pytest.raises(ConfigError, match="cave.preset"):
        preset("atlantis")


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_length_validation_never_lets_bad_values_through(x):
    try:
        spec = preset("paper", length_m=x)
    except ConfigError as err:
        assert "cave.length_m" in str(err)
    else:
        assert 10.0 <= spec.length_m <= 200_000.0
