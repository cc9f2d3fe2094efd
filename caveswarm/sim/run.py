"""Drive a world with a team policy until its mission ends."""

from __future__ import annotations

from caveswarm.sim.world import FAILED, World


def run_world(world: World, policy, progress=None, max_steps: int = 10_000_000) -> World:
    """Drive `world` with `policy` until the mission completes, times out, or the policy has
    nothing left to do and no data can still reach Base 0 (outcome "plan_done"; data stranded
    at robots out of radio reach stays counted as buffered)."""
    policy.reset(world)
    steps = 0
    while not world.done and steps < max_steps:
        world.step(policy.act(world))
        steps += 1
        if progress is not None:
            progress(world)
        idle = (world.free | (world.status == FAILED)).all() and world.deliverable_bytes() == 0
        if policy.finished and idle and not world.done:
            world.end("plan_done")
    world.steps = steps
    return world
