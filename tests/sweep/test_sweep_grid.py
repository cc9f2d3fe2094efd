"""Sweep files: expansion into runs, stable run keys, and validation errors that name the field."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.sweep.grid import DEFAULT_RUN, load_sweep, run_key, sweep_from_dict, with_run


def test_grid_zip_and_seeds_expand_in_order(write_sweep):
    path = write_sweep(
        """
        base = "paper_250m"
        seeds = [4, 9]
        [vary]
        cave.length_m = [250, 500]
        "mission.resolution_mm2_per_px" = [5, 10, 80]
        [zip]
        radio.range_m = [20.0, 30.0]
        radio.model = ["disk_los", "log_distance"]
        """
    )
    sweep = load_sweep(path)
    runs = sweep.runs()
    assert sweep.name == "s" and sweep.run == DEFAULT_RUN
    assert len(runs) == 2 * 3 * 2 * 2
    assert sweep.params == [
        "cave.length_m",
        "mission.resolution_mm2_per_px",
        "radio.range_m",
        "radio.model",
    ]
    # Last grid key fastest, then the zip, seeds innermost.
    first = runs[0]
    assert first.params == {
        "cave.length_m": 250,
        "mission.resolution_mm2_per_px": 5,
        "radio.range_m": 20.0,
        "radio.model": "disk_los",
    }
    assert [r.seed for r in runs[:4]] == [4, 9, 4, 9]
    assert runs[2].params["radio.model"] == "log_distance"
    assert runs[4].params["mission.resolution_mm2_per_px"] == 10
    # Zipped lists move together, never crossed.
    assert {(r.params["radio.range_m"], r.params["radio.model"]) for r in runs} == {
        (20.0, "disk_los"),
        (30.0, "log_distance"),
    }
    # Each run is the base scenario with exactly its parameters set.
    s = Scenario.from_dict(runs[-1].scenario)
    assert (s.cave.spec().length_m, s.mission.resolution_mm2_per_px, s.seed) == (500, 80, 9)
    assert (s.radio.model, s.radio.range_m, s.team.n_robots) == ("log_distance", 30.0, 11)
    assert [r.index for r in runs] == list(range(len(runs)))
    assert len({r.key for r in runs}) == len(runs)


def test_a_zipped_list_may_repeat_values():
    sweep = sweep_from_dict(
        {
            "zip": {
                "cave.length_m": [250.0, 250.0, 500.0],
                "mission.resolution_mm2_per_px": [5.0, 80.0, 80.0],
            }
        }
    )
    assert [tuple(r.params.values()) for r in sweep.runs()] == [
        (250.0, 5.0),
        (250.0, 80.0),
        (500.0, 80.0),
    ]


def test_several_zip_groups_cross_each_other():
    sweep = sweep_from_dict(
        {
            "base": {"cave": {"length_m": 100.0}},
            "zip": [
                {"radio.range_m": [10.0, 20.0], "radio.model": ["disk_los", "log_distance"]},
                {"faults": {"losses": [[], [{"robot": 0, "t_s": 60.0}]]}},
            ],
        }
    )
    runs = sweep.runs()
    assert len(runs) == 4
    assert sweep.params == ["radio.range_m", "radio.model", "faults.losses"]
    assert [len(Scenario.from_dict(r.scenario).faults.losses) for r in runs] == [0, 1, 0, 1]


def test_seed_count_and_inline_base_over_a_file(write_sweep):
    path = write_sweep(
        """
        seeds = 3
        [base]
        file = "paper_1km"
        mission.resolution_mm2_per_px = 30
        """
    )
    runs = load_sweep(path).runs()
    assert [r.seed for r in runs] == [0, 1, 2]
    s = Scenario.from_dict(runs[0].scenario)
    assert s.name == "paper_1km" and s.mission.resolution_mm2_per_px == 30
    assert s.cave.spec().length_m == 1000.0


def test_base_file_is_found_beside_the_sweep_file(tmp_path, write_sweep):
    (tmp_path / "mine.toml").write_text('name = "mine"\n[cave]\nlength_m = 77.0\n')
    run = load_sweep(write_sweep('base = "mine.toml"\n')).runs()[0]
    assert Scenario.from_dict(run.scenario).cave.spec().length_m == 77.0


def test_run_keys_are_stable_and_hash_the_resolved_scenario():
    a = sweep_from_dict(
        {"base": "paper_250m", "vary": {"cave.length_m": [500, 1000]}, "seeds": [0, 1]}
    )
    b = sweep_from_dict(
        {
            "base": "paper_250m",
            "vary": {"cave.length_m": [1000.0, 500.0]},
            "seeds": [1, 0],
            "name": "renamed",
            "metrics": ["time_s"],
        }
    )
    # Same scenarios, different order, names, int vs float: the same keys.
    assert {r.key for r in a.runs()} == {r.key for r in b.runs()}
    by_key = {r.key: r for r in b.runs()}
    for r in a.runs():
        assert by_key[r.key].seed == r.seed
    # The key is the hash of the resolved scenario and nothing else.
    r = a.runs()[0]
    assert r.key == run_key(Scenario.from_dict(r.scenario).model_dump())
    other = Scenario.from_dict(r.scenario).with_overrides({"camera.compression": 11.0})
    assert run_key(other.model_dump()) != r.key


@settings(max_examples=25, deadline=None)
@given(
    lengths=st.lists(st.integers(50, 3000), min_size=1, max_size=4, unique=True),
    ranges=st.lists(st.floats(5.0, 80.0), min_size=1, max_size=3, unique=True),
    n_seeds=st.integers(1, 3),
)
def test_run_count_is_the_product_and_keys_are_distinct(lengths, ranges, n_seeds):
    sweep = sweep_from_dict(
        {"vary": {"cave": {"length_m": lengths}, "radio.range_m": ranges}, "seeds": n_seeds}
    )
    runs = sweep.runs()
    assert len(runs) == len(lengths) * len(ranges) * n_seeds
    assert len({r.key for r in runs}) == len(runs)
    combos = {(r.params["cave.length_m"], r.params["radio.range_m"], r.seed) for r in runs}
    assert len(combos) == len(runs)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"vary": {"cave.length_m": [250, -5]}}, "vary.cave.length_m"),
        ({"vary": {"team": {"n_robots": [0]}}}, "vary.team.n_robots"),
        ({"vary": {"radio.model": ["telepathy"]}}, "vary.radio.model"),
        ({"vary": {"radio.colour": ["red"]}}, "vary.radio.colour"),
        ({"vary": {"cave.length_m": 250}}, "vary.cave.length_m"),
        ({"vary": {"cave.length_m": []}}, "vary.cave.length_m"),
        ({"vary": {"cave.length_m": [250, 250.0]}}, "vary.cave.length_m"),
        ({"vary": {"seed": [1, 2]}}, "vary.seed"),
        ({"zip": {"faults.losses": [[{"robot": -1, "t_s": 5.0}]]}}, "zip.faults.losses.0.robot"),
        ({"zip": {"radio.range_m": [10.0, 20.0], "radio.model": ["disk_los"]}}, "zip"),
        ({"zip": {"radio.range_m": [10.0, 10.0], "radio.model": ["disk_los"] * 2}}, "zip"),
        (
            {"zip": [{"radio.range_m": [10.0]}, {"cave.length_m": [5.0, 9.0]}]},
            "zip.cave.length_m",
        ),
        (
            {"vary": {"radio.range_m": [10.0]}, "zip": {"radio.range_m": [20.0]}},
            "zip.radio.range_m",
        ),
        ({"seeds": 0}, "seeds"),
        ({"seeds": [1, 1]}, "seeds"),
        ({"seeds": "many"}, "seeds"),
        ({"metrics": "time_s"}, "metrics"),
        ({"run": "no_colon"}, "run"),
        ({"base": "atlantis"}, "base.file"),
        ({"base": {"radio": {"model": "smoke"}}}, "base.radio.model"),
        ({"base": {"cave": {"width_m": 0.1}}}, "base.cave.width_m"),
        ({"bsae": "paper_1km"}, "bsae"),
    ],
)
def test_validation_errors_name_the_field(data, field):
    with pytest.raises(ConfigError) as err:
        sweep_from_dict(data)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field} = ")


def test_bad_files_name_the_sweep(tmp_path, write_sweep):
    with pytest.raises(ConfigError) as err:
        load_sweep(tmp_path / "none.toml")
    assert err.value.field == "sweep"
    with pytest.raises(ConfigError) as err:
        load_sweep(write_sweep("vary = [1,"))
    assert err.value.field == "sweep" and "TOML" in err.value.allowed


def test_definition_is_kept_whole(write_sweep):
    text = 'description = "d"\nmetrics = ["time_s"]\n[vary]\ncave.length_m = [100, 200]\n'
    sweep = load_sweep(write_sweep(text))
    d = sweep.definition()
    assert d["source"] == text and d["metrics"] == ["time_s"] and d["description"] == "d"
    assert d["vary"] == {"cave.length_m": [100, 200]}
    assert d["base"] == {}  # no base: the default scenario


def test_another_run_function_keeps_the_runs():
    sweep = sweep_from_dict({"vary": {"cave.length_m": [100, 200]}, "metrics": ["fuel_used_kg"]})
    other = with_run(sweep, "caveswarm.sweep.analytic:table4_model")
    assert other.run == "caveswarm.sweep.analytic:table4_model" and sweep.run == DEFAULT_RUN
    assert (other.metrics, sweep.metrics) == (None, ["fuel_used_kg"])
    assert [r.key for r in other.runs()] == [r.key for r in sweep.runs()]
    with pytest.raises(ConfigError) as err:
        with_run(sweep, "caveswarm.sweep.analytic.table4_model")
    assert err.value.field == "--run"
