"""`caveswarm relays`: count, positions and eq. 7 comparison; bad input is a ConfigError."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner, Result

from caveswarm.cli_radio import relays_cmd
from caveswarm.errors import ConfigError


def run(*args: str) -> Result:
    return CliRunner().invoke(relays_cmd, list(args))


def test_text_output_paper_1km():
    res = run("--preset", "paper", "--length", "1000")
    assert res.exit_code == 0, res.output
    assert "robots needed: 36 (Base 0 + Base 1 + 34 relays)" in res.output
    assert "eq. 7" in res.output and ": 36 (plan +0)" in res.output
    rows = [ln.split() for ln in res.output.splitlines()[4:]]
    assert len(rows) == 34 and rows[0][-1] == "base1" and float(rows[-1][2]) == 1000.0


def test_json_and_csv_agree():
    js = json.loads(run("--length", "250", "--format", "json").output)
    assert js["robots"] == js["eq7_robots"] == 11 and js["difference"] == 0
    assert [r["station_m"] for r in js["relay_positions"]][-2:] == [240.0, 250.0]
    csv = run("--length", "250", "--format", "csv").output.splitlines()
    assert csv[0].startswith("relay,passage,station_m") and len(csv) == 1 + js["relays"]


@pytest.mark.parametrize(
    "args, field",
    [
        (("--range", "0"), "--range"),
        (("--range", "nan"), "--range"),
        (("--format", "yaml"), "relays.format"),
        (("--preset", "atlantis"), "cave.preset"),
        (("--length", "5"), "cave.length_m"),
    ],
)
def test_bad_input_is_a_config_error(args, field):
    res = run(*args)
    assert isinstance(res.exception, ConfigError)
    assert res.exception.field == field
