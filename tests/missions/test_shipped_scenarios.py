"""The shipped scenarios are a contract: each one reaches its goal with its own policy, or says
in its header why it cannot, and the mission shows that very limit.

A scenario file declares its outcome on one header line:
    # expect: complete
    # expect: infeasible (KIND): why, in words
where KIND is a limit of `caveswarm.sim.diagnosis` (propellant, radio, time_limit, failures).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from caveswarm.config import SCENARIO_DIR, Scenario
from caveswarm.missions import make_policy
from caveswarm.sim.diagnosis import diagnose
from caveswarm.sim.run import run_world
from caveswarm.sim.world import World

SHIPPED = sorted(SCENARIO_DIR.glob("*.toml"))
_EXPECT = re.compile(r"^# expect: (complete|infeasible \((\w+)\): \S.*)$")
LIMITS = ("propellant", "radio", "time_limit", "failures")


def expectation(path: Path) -> tuple[str, str | None]:
    """("complete", None) or ("infeasible", limit kind) from the file's header line."""
    found = [m for line in path.read_text().splitlines() if (m := _EXPECT.match(line))]
    if len(found) != 1:
        raise AssertionError(f"{path.name}: needs exactly one '# expect: ...' header line")
    m = found[0]
    return ("complete", None) if m.group(1) == "complete" else ("infeasible", m.group(2))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_scenario_declares_its_outcome(path):
    kind, limit = expectation(path)
    assert kind == "complete" or limit in LIMITS
    Scenario.load(path)  # and it loads


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_meets_its_declared_outcome(path):
    kind, limit = expectation(path)
    sc = Scenario.load(path)
    world = run_world(World(sc), make_policy(sc.mission.policy, sc.mission.policy_params))
    s, d = world.summary(), diagnose(world)
    assert s["panoramas"] > 0 and s["delivered_fraction"] > 0.0  # never idle, never nothing
    if kind == "complete":
        assert s["outcome"] == "complete", d["text"]
        assert s["delivered_fraction"] >= sc.mission.coverage_fraction - 1e-12
    else:
        assert not d["goal_reached"]
        assert limit in [lim["kind"] for lim in d["limits"]], d["text"]
