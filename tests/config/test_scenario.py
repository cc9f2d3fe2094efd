"""Scenario files: every shipped one loads; bad values name their dotted field."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from caveswarm.config import SCENARIO_DIR, Scenario
from caveswarm.errors import ConfigError


@pytest.mark.parametrize("path", sorted(SCENARIO_DIR.glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    s = Scenario.load(path)
    assert s.name == path.stem
    s.cave.spec()


def test_load_by_name_and_overrides():
    s = Scenario.load("paper_1km")
    assert s.cave.spec().length_m == 1000.0
    t = s.with_overrides({"cave.length_m": 500.0, "seed": 3, "team.n_robots": 19})
    assert (t.cave.spec().length_m, t.seed, t.team.n_robots) == (500.0, 3, 19)
    assert s.cave.spec().length_m == 1000.0  # the original is untouched


@pytest.mark.parametrize(("data", "field"), [
    ({"team": {"n_robots": 0}}, "team.n_robots"),
    ({"team": {"n_robots": "many"}}, "team.n_robots"),
    ({"radio": {"model": "telepathy"}}, "radio.model"),
    ({"radio": {"range_m": -3}}, "radio.range_m"),
    ({"mission": {"coverage_fraction": 1.5}}, "mission.coverage_fraction"),
    ({"camera": {"criterion": "vibes"}}, "camera.criterion"),
    ({"cave": {"preset": "atlantis"}}, "cave.preset"),
    ({"cave": {"width_m": 0.1}}, "cave.width_m"),
    ({"cave": {"colour": "red"}}, "cave.colour"),
    ({"teem": {}}, "teem"),
    ({"faults": {"rockfalls": [{"t_s": -1, "station_m": 3}]}}, "faults.rockfalls.0.t_s"),
])
def test_bad_values_name_the_field(data, field):
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict(data)
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Scenario.load(bad)
    with pytest.raises(ConfigError, match="no such file"):
        Scenario.load(tmp_path / "missing.toml")


# Generating nested dictionaries can be slow on a cold, shared machine: not the test's concern.
@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(st.dictionaries(st.sampled_from(["seed", "name", "team", "mission", "radio"]),
                       st.one_of(st.integers(), st.floats(), st.text(max_size=5),
                                 st.dictionaries(st.text(max_size=8), st.integers(),
                                                 max_size=2)), max_size=3))
def test_fuzzed_scenarios_either_validate_or_raise_config_error(data):
    try:
        Scenario.from_dict(data)
    except ConfigError as err:
        assert err.field
