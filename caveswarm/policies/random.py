"""The floor to beat: every free robot does something random (after descending)."""

from __future__ import annotations

import numpy as np

from caveswarm.cave.passage import along_passage
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.world import ACTIVE, STOWED, World


class RandomTeam:
    """Each free robot in the cave picks uniformly among: hop up to `max_hop_m` along its
    passage (either way, random lateral offset), take a panorama, or hold for 10 s. Draws come
    from the world's policy stream, so a seed gives the same mission every time."""

    name = "random"

    def __init__(self, max_hop_m: float = 10.0):
        self.max_hop_m = max_hop_m
        self.finished = False

    def reset(self, world: World) -> None:
        self.rng = world.rng["policy"]
        self.finished = False

    def act(self, world: World) -> Actions:
        actions = Actions.none(world.n)
        free = world.free
        actions.set(np.flatnonzero(free & (world.status == STOWED)), Act.DESCEND)
        idx = np.flatnonzero(free & (world.status == ACTIVE))
        if idx.size == 0:
            return actions
        choice = self.rng.integers(0, 3, idx.size)
        delta = self.rng.uniform(-self.max_hop_m, self.max_hop_m, idx.size)
        half = 0.5 * world.cave.spec.floor_fraction * world.cave.spec.width_m
        offset = self.rng.uniform(-1.0, 1.0, idx.size) * max(half - 0.3, 0.0)
        hop = idx[choice == 0]
        if hop.size:
            target = along_passage(world.cave, world.pos[hop], delta[choice == 0],
                                   offset[choice == 0], world.robot.radius_m)
            ok = np.isfinite(target).all(axis=1)
            actions.set(hop[ok], Act.HOP, target[ok])
            actions.set(hop[~ok], Act.HOLD, duration_s=10.0)
        actions.set(idx[choice == 1], Act.PANORAMA)
        actions.set(idx[choice == 2], Act.HOLD, duration_s=10.0)
        return actions
