"""Missions run to their end: a scenario and a named team policy in, the mission's metrics out.

This sits above both the world simulation and the policies, and is what the sweeps, the CLI
and `table4 --simulate` call.
"""

from __future__ import annotations

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.sim.run import run_world
from caveswarm.sim.world import ACTIVITIES, World, WorldOptions


def make_policy(name: str, params: dict | None = None, operations: str = "parallel"):
    """A scripted team policy by name (see `caveswarm.policies`) with its parameters, sequenced
    by `operations` ("parallel": the policy alone; "paper": `policies.paper_ops.PaperOps`)."""
    from caveswarm.policies import OPERATIONS, POLICIES

    if name not in POLICIES:
        raise ConfigError("mission.policy", name, f"must be one of {', '.join(POLICIES)}")
    if operations != "parallel" and operations not in OPERATIONS:
        raise ConfigError(
            "mission.operations", operations, f"must be one of parallel, {', '.join(OPERATIONS)}"
        )
    try:
        policy = POLICIES[name](**(params or {}))
    except TypeError as exc:
        raise ConfigError(
            "mission.policy_params", sorted(params or {}), f"not parameters of {name} ({exc})"
        ) from None
    return policy if operations == "parallel" else OPERATIONS[operations](policy)


def run_mission(
    scenario: Scenario,
    options: WorldOptions | None = None,
    explorer_metrics: bool = False,
    cave=None,
) -> dict[str, object]:
    """Simulate the scenario with its policy; the mission's summary and time breakdown
    (robot-seconds per activity; with `explorer_metrics`, the bucket brigade explorer's own).
    `cave`: the scenario's cave, already built (a search runs many teams in one cave)."""
    mission = scenario.mission
    policy = make_policy(mission.policy, mission.policy_params, mission.operations)
    world = run_world(World(scenario, cave=cave, options=options), policy)
    metrics = dict(world.summary())
    metrics.update({f"robot_s_{k}": v for k, v in world.time_breakdown().items()})
    metrics["steps"] = world.steps
    if hasattr(policy, "metrics"):  # the policy's own accounting (the paper's laying phase)
        metrics.update(policy.metrics())
    if explorer_metrics:
        e = getattr(policy, "explorer", world.n - 1)
        for k, name in enumerate(ACTIVITIES):
            metrics[f"explorer_{name}_s"] = float(world.time_in_s[e, k])
        metrics["explorer_hop_s"] = metrics["explorer_hopping_s"]
    return metrics
