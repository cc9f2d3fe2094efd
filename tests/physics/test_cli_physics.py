from pathlib import Path

import pytest
from click.testing import CliRunner

from caveswarm.cli_physics import (
    _EXTRA_FIGURES,
    figure_functions,
    figures_cmd,
    propellant_rows,
    propellants_cmd,
    register_figure,
)
from caveswarm.errors import ConfigError


def test_propellants_table_beside_paper():
    rows = propellant_rows("mars")
    assert len(rows) == 10
    k = next(r for r in rows if r["name"] == "kerosene/H2O2")
    assert k["paper_flight_time_s"] == 400
    assert 150 < k["our_hover_s"] < 170  # 0.5 kg load, FACTS formula
    # FACTS.md: the paper's times imply 1.07 to 1.22 kg, more than the budget holds.
    implied = [r["implied_load_kg"] for r in rows]
    assert 1.06 < min(implied) and max(implied) < 1.23
    assert not any(r["fits_budget"] for r in rows)
    out = CliRunner().invoke(propellants_cmd, ["--body", "moon"])
    assert out.exit_code == 0 and "kerosene/H2O2" in out.output and "1.62" in out.output


def test_propellants_bad_load_is_config_error():
    res = CliRunner().invoke(propellants_cmd, ["--propellant-kg", "0.9"])
    assert isinstance(res.exception, ConfigError)
    assert "propellant_kg" in str(res.exception)


def test_figures_writes_requested_and_registered(tmp_path: Path):
    calls = []

    def extra_figure(out_dir: Path) -> list[Path]:
        calls.append(out_dir)
        return []

    register_figure(extra_figure)
    assert extra_figure in figure_functions()
    try:
        res = CliRunner().invoke(
            figures_cmd,
            ["--out", str(tmp_path), "--only", "fig7_attitude", "--only", "extra_figure"],
        )
    finally:
        _EXTRA_FIGURES.remove(extra_figure)
    assert res.exit_code == 0, res.output
    assert (tmp_path / "fig7_attitude.png").stat().st_size > 10_000
    assert calls == [tmp_path]
    assert not list(tmp_path.glob(".*tmp*"))
    res = CliRunner().invoke(figures_cmd, ["--out", str(tmp_path), "--only", "nope"])
    assert isinstance(res.exception, ConfigError)


@pytest.mark.parametrize("name", ["fig8_navigation", "hop_side_view"])
def test_other_physics_figures(tmp_path: Path, name: str):
    fn = next(f for f in figure_functions() if f.__name__ == name)
    (path,) = fn(tmp_path)
    assert path.exists() and path.stat().st_size > 10_000
