"""`caveswarm table4`: formats parse, the fit verdict is printed, bad input is a ConfigError."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from caveswarm.cli_mapping import table4_cmd
from caveswarm.errors import ConfigError


def run(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(table4_cmd, list(args))


def test_default_markdown_is_the_paper_layout() -> None:
    res = run()
    assert res.exit_code == 0, res.output
    out = res.output
    assert "WITHIN 1.2 min of all 24 paper cells" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("|")]
    assert len(lines) == 2 + 1 + 6  # header, rule, robots, six resolutions
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[2:5] == ["0.25 km", "fit", "eq9"] and "2 km" in header
    robots = [c.strip() for c in lines[2].strip("|").split("|")]
    assert "36 / 36" in robots and "69 / 69" in robots
    five = [c.strip() for c in lines[3].strip("|").split("|")]
    assert five[0] == "5" and five[1].startswith("1.959 (1.96)")
    assert five[2] == "83" and five[3] == "83.1 +0.1"


def test_csv_parses() -> None:
    res = run("--format", "csv")
    assert res.exit_code == 0
    rows = list(csv.DictReader(io.StringIO(res.output)))
    assert len(rows) == 6 * 4 * 2
    fit = [r for r in rows if r["model"] == "paper_fit"]
    assert all(abs(float(r["diff_min"])) <= 1.2 for r in fit)
    cell = next(r for r in fit if r["length_m"] == "1000.0" and r["res_mm2_per_px"] == "5.0")
    assert float(cell["paper_map_time_min"]) == 303.0 and int(cell["robots"]) == 36


def test_json_parses_and_blank_outside_the_paper() -> None:
    res = run("--format", "json", "--lengths", "250,5km", "--resolutions", "5,7")
    assert res.exit_code == 0
    doc = json.loads(res.output)
    assert doc["paper_fit_check"]["within_tolerance"] is True
    assert doc["lengths_m"] == [250.0, 5000.0]
    assert doc["paper_map_time_min"] == [[83.0, None], [None, None]]
    assert doc["robots"] == [11, 169] and doc["paper_robots"] == [11.0, None]
    names = [m["name"] for m in doc["models"]]
    assert names == ["paper_fit", "eq9_literal"]
    assert all(m["assumptions"] for m in doc["models"])


def test_model_choice_and_simulated_cell() -> None:
    res = run("--model", "paper_fit,simulated", "--lengths", "250", "--resolutions", "80",
              "--workers", "1")
    assert res.exit_code == 0, res.output
    assert "eq9" not in res.output.split("\n\n")[1]
    assert "n/a" not in res.output
    # The simulated cell is a real mission: its breakdown is printed beside the table.
    assert "| 250 | 80 | 11 |" in res.output


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("--lengths", "abc"), "--lengths"),
        (("--lengths", "250,-5"), "--lengths"),
        (("--resolutions", "5,0"), "--resolutions"),
        (("--resolutions", "5km"), "--resolutions"),
        (("--format", "xml"), "--format"),
        (("--model", "nope"), "--model"),
    ],
)
def test_bad_input_is_a_config_error(args: tuple[str, ...], field: str) -> None:
    res = run(*args)
    assert isinstance(res.exception, ConfigError)
    assert res.exception.field == field


def test_plot_is_written_whole(tmp_path: Path) -> None:
    out = tmp_path / "t4.png"
    res = run("--plot", str(out), "--format", "csv")
    assert res.exit_code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t4.png"]  # no temporary left
    bad = tmp_path / "t4.nope"
    res = run("--plot", str(bad))
    assert isinstance(res.exception, ConfigError)
    assert not bad.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t4.png"]
