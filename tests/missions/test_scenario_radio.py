"""Every shipped scenario's bases can talk: data imaged in the cave has a way to Base 0."""

from __future__ import annotations

import pytest

from caveswarm.config import SCENARIO_DIR, Scenario
from caveswarm.radio.relays import plan_relays
from caveswarm.sim.world import build_cave

SHIPPED = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.slow
def test_base1_hears_base0_without_relays_in_the_shaft(name):
    """Relays cannot stand in a vertical shaft (robots hop between floors), so a shaft deeper
    than the radio range cuts the cave off from Base 0: the Moon's 85 m shaft under a 30 m
    radio did, and its mission delivered nothing (0 panoramas: no stop was ever in reach)."""
    sc = Scenario.load(name)
    plan = plan_relays(build_cave(sc), range_m=sc.radio.range_m)
    assert plan.shaft_relays == 0
