"""The paper's operations: the relay chain laid one robot at a time, then the explorer maps.

The reading of eqs. 8 and 9 that the paper's Table 4 implies (docs/paper.md, "The paper's
operations"), as a wrapper around a team policy that plans relay slots (the bucket brigade):

1. Everyone descends the skylight (as in the parallel operations).
2. The chain is laid one relay at a time, nearest slot first. The relays not yet placed move as
   one convoy: the next relay hops (or travels, if its slot is more than one hop away) to its
   slot and the convoy moves with it, so each placement costs one relay-spacing hop, eq. 8's
   d/30 hops of t_h1 (eq. 9's first term). Landing errors are taken up by short correction hops
   until the relay stands at its slot, as in the parallel operations.
3. The placed relay then dwells: one turret turn (a panorama, 60 s at 1 rpm) surveying its
   landing site, before the next relay is sent. This is eq. 9's one minute per relay hop (its
   T_h term counts the d/30 relay hops) and a real action: its images are mapped and sent home
   like any other.
4. Only then does the explorer, which waited at the foot of the shaft, start mapping, exactly
   as the wrapped policy does it (a panorama every 2R with the paper's stops): eq. 9's
   (d/(2R)) (t_h2 + 1).

Everything after the chain is laid is the wrapped policy's own decisions. A failure during the
laying (a robot lost, a relay that cannot reach its slot) ends the laying early and hands the
team to the wrapped policy, whose recovery (closing ranks) takes over from there.
"""

from __future__ import annotations

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.world import ACTIVE, FAILED, STOWED, World

# A relay counts as at its slot within this distance (m): the bucket brigade's own tolerance,
# so the wrapped policy finds the laid relays in place.
ARRIVE_M = 0.05
# Correction hops a relay may take to reach its slot before the laying gives up (the bucket
# brigade's limit of moves toward one goal).
MAX_TRIES = 8


class PaperOps:
    """Sequential operations over `inner`, a team policy with relay slots (`slot_point`, one
    row per slot, nearest the base first) and `mappers` (the robots that are not relays)."""

    name = "paper_ops"

    def __init__(self, inner, max_hop_m: float | None = None):
        for attr in ("reset", "act"):
            if not callable(getattr(inner, attr, None)):
                raise ConfigError(
                    "mission.operations",
                    "paper",
                    f"needs a team policy ({type(inner).__name__} has no {attr})",
                )
        self.inner = inner
        self.max_hop_m = float(max_hop_m or getattr(inner, "max_hop_m", 30.0))
        self.finished = False

    @property
    def explorer(self) -> int:
        return self.inner.explorer

    def reset(self, world: World) -> None:
        self.inner.reset(world)
        if not hasattr(self.inner, "slot_point") or not hasattr(self.inner, "mappers"):
            raise ConfigError(
                "mission.operations",
                "paper",
                f"needs a policy that plans relay slots, not {self.inner.name}",
            )
        slots = np.asarray(self.inner.slot_point, np.float64).reshape(-1, 3)
        mappers = set(self.inner.mappers)
        relays = [i for i in range(world.n) if i not in mappers][: len(slots)]
        self.relays = relays
        self.slots = slots[: len(relays)]
        self.phase = "descend" if relays else "map"
        self.k = 0  # the placement under way
        self.step = "send"  # send -> correct -> survey -> (next placement)
        self.tries = 0
        self.last_pos = world.pos.copy()
        # Per placement: robot, slot, time sent, time at the slot (survey begins), time done.
        self.placements: list[dict[str, float]] = []
        self.t_descended = 0.0
        self.t_laid = 0.0
        self.finished = False

    # -- decisions -------------------------------------------------------------------------
    def act(self, world: World) -> Actions:
        if self.phase == "map":
            actions = self.inner.act(world)
            self.finished = self.inner.finished
            return actions
        actions = Actions.none(world.n)
        free = world.free
        if (world.status == FAILED).any():
            return self._hand_over(world, "a robot failed during the laying")
        if self.phase == "descend":
            stowed = free & (world.status == STOWED)
            actions.set(np.flatnonzero(stowed), Act.DESCEND)
            if stowed.any() or not (free & (world.status == ACTIVE)).all():
                return actions
            self.phase, self.t_descended = "lay", world.t
        return self._lay(world, actions, free)

    def _lay(self, world: World, actions: Actions, free: np.ndarray) -> Actions:
        r = self.relays[self.k]
        convoy = self.relays[self.k + 1 :]
        if not free[r] or not all(free[j] for j in convoy):
            return actions  # the relay (or the convoy) is still flying or surveying
        slot = self.slots[self.k]
        if self.step == "survey":  # the dwell is over: this relay is placed
            self.placements[-1]["t_done_s"] = world.t
            self.k += 1
            self.step, self.tries = "send", 0
            if self.k == len(self.relays):
                self.t_laid = world.t
                return self._hand_over(world, "")
            return self._lay(world, actions, free)
        gap = float(np.linalg.norm(world.pos[r] - slot))
        if self.step == "send":
            self.placements.append(
                {
                    "robot": r,
                    "slot": self.k,
                    "t_sent_s": world.t,
                    "t_at_slot_s": np.nan,
                    "t_done_s": np.nan,
                }
            )
            self._move(actions, [r, *convoy], slot, gap)
            self.step = "correct"
        elif gap >= ARRIVE_M:
            moved = np.linalg.norm(world.pos[r] - self.last_pos[r]) > 1e-9
            self.tries += 1
            if self.tries > MAX_TRIES or (not moved and self.tries > 1):
                return self._hand_over(world, "a relay could not reach its slot")
            self._move(actions, [r], slot, gap)
        else:
            self.placements[-1]["t_at_slot_s"] = world.t
            actions.set(r, Act.PANORAMA)  # the dwell: one turret turn of its landing site
            self.step = "survey"
        self.last_pos = world.pos.copy()
        return actions

    def _move(self, actions: Actions, robots: list[int], point: np.ndarray, gap: float) -> None:
        """One hop to `point`, or a travel (a route of hops) if it is more than a hop away."""
        actions.set(
            np.array(robots, np.int64),
            Act.TRAVEL if gap > self.max_hop_m else Act.HOP,
            np.repeat(point[None], len(robots), axis=0),
        )

    def _hand_over(self, world: World, why: str) -> Actions:
        """The laying is over (done, or cut short by `why`): the wrapped policy runs the rest."""
        self.phase = "map"
        self.abort_reason = why
        if not self.t_laid:
            self.t_laid = world.t
        actions = self.inner.act(world)
        self.finished = self.inner.finished
        return actions

    # -- accounting ------------------------------------------------------------------------
    def metrics(self) -> dict[str, float]:
        """Where the laying's time went (s): descent, relay moves (hops, travels and
        correction hops, the convoy flying alongside), dwells (surveys), and its end."""
        done = [p for p in self.placements if np.isfinite(p["t_done_s"])]
        move = sum(p["t_at_slot_s"] - p["t_sent_s"] for p in done)
        dwell = sum(p["t_done_s"] - p["t_at_slot_s"] for p in done)
        return {
            "relays_placed": len(done),
            "descent_s": self.t_descended,
            "laying_s": self.t_laid - self.t_descended if self.t_laid else 0.0,
            "laying_move_s": move,
            "laying_dwell_s": dwell,
            "chain_laid_s": self.t_laid,
            "laying_cut_short": getattr(self, "abort_reason", ""),
        }
