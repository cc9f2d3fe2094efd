"""Rewards of the caveswarm environment: one team reward per step, shared among the agents.

Team reward of a step (all weights in `RewardConfig`, per unit shown):

    r = delivered * 100 * d(delivered_fraction)      per cent of the target wall newly delivered
                                                      to Base 0 at the target resolution
      + imaged * 100 * d(imaged_fraction)             per cent newly imaged (not yet delivered):
                                                      shaping, 0 by default
      - fuel_per_kg * d(propellant used, kg)
      - time_per_h * d(mission clock, h)
      - lost_robot * (robots failed this step)
      - disconnected_per_robot_h * (alive robots in the cave with no route to Base 0)
                                   * d(mission clock, h)

Only data that reached Base 0 earns the main term, so a map left in a cut-off robot's buffer is
worth nothing, as in the paper. `share="team"` gives every agent the whole team reward (the
usual cooperative setting); `share="split"` divides it equally among the agents alive at the
start of the step, so the per-agent rewards sum to the team reward.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from caveswarm.errors import ConfigError
from caveswarm.sim.world import ACTIVE, FAILED, World

REWARD_TERMS = ("delivered", "imaged", "fuel", "time", "lost", "disconnected")


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the team reward (see the module doc for the units)."""

    delivered: float = 1.0
    imaged: float = 0.0
    fuel_per_kg: float = 1.0
    time_per_h: float = 0.0
    lost_robot: float = 5.0
    disconnected_per_robot_h: float = 0.0
    share: str = "team"

    def __post_init__(self) -> None:
        if self.share not in ("team", "split"):
            raise ConfigError("reward.share", self.share, "must be 'team' or 'split'")
        for k, v in asdict(self).items():
            if k != "share" and not np.isfinite(v):
                raise ConfigError(f"reward.{k}", v, "must be finite")

    @classmethod
    def of(cls, value: RewardConfig | dict | None) -> RewardConfig:
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        try:
            return cls(**value)
        except TypeError as exc:
            raise ConfigError("reward", sorted(value), f"unknown weight ({exc})") from None


class RewardTracker:
    """Keeps last step's totals and turns their changes into the team reward."""

    def __init__(self, config: RewardConfig):
        self.config = config

    def reset(self, world: World, imaged_area_m2: float) -> None:
        self.delivered = world.delivered_fraction
        self.imaged = imaged_area_m2
        self.fuel_kg = float(world.fuel_kg.sum())
        self.t_s = world.t
        self.failed = int((world.status == FAILED).sum())

    def step(
        self, world: World, imaged_area_m2: float, disconnected: int
    ) -> tuple[float, dict[str, float]]:
        """Team reward since the last call, and its terms (already weighted)."""
        c = self.config
        target = max(world.target_area_m2, 1e-12)
        dt_h = (world.t - self.t_s) / 3600.0
        failed = int((world.status == FAILED).sum())
        fuel = float(world.fuel_kg.sum())
        terms = {
            "delivered": c.delivered * 100.0 * (world.delivered_fraction - self.delivered),
            "imaged": c.imaged * 100.0 * (imaged_area_m2 - self.imaged) / target,
            "fuel": -c.fuel_per_kg * max(self.fuel_kg - fuel, 0.0),
            "time": -c.time_per_h * dt_h,
            "lost": -c.lost_robot * (failed - self.failed),
            "disconnected": -c.disconnected_per_robot_h * disconnected * dt_h,
        }
        self.delivered = world.delivered_fraction
        self.imaged = imaged_area_m2
        self.fuel_kg = fuel
        self.t_s = world.t
        self.failed = failed
        return float(sum(terms.values())), terms

    def shares(self, team_reward: float, n_alive: int) -> float:
        """One agent's reward."""
        if self.config.share == "split":
            return team_reward / max(n_alive, 1)
        return team_reward


def disconnected_count(world: World) -> int:
    """Alive robots in the cave (descended) with no radio route to Base 0."""
    return int(((world.status == ACTIVE) & ~world.connected()).sum())
