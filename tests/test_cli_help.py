"""Help strings that list choices list what the code accepts: the cave presets from `PRESETS`."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from caveswarm.cave.spec import PRESETS
from caveswarm.cli import cli


@pytest.mark.parametrize("command", ["generate", "relays"])
def test_preset_help_names_every_preset(command):
    out = CliRunner().invoke(cli, [command, "--help"], terminal_width=200)
    assert out.exit_code == 0, out.output
    line = next(ln for ln in out.output.splitlines() if "--preset" in ln)
    listed = re.search(r"preset ?[:(] ?([a-z_0-9, ]+)", line, re.IGNORECASE).group(1)
    assert [n.strip() for n in listed.split(",")] == list(PRESETS)
