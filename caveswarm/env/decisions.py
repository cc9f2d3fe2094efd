"""`DecisionWorld`: one World seen decision by decision (the MacDec-POMDP view of docs/env.md).

The World's actions are macro-actions that last seconds to minutes, so at any moment only a few
robots (mostly one) have a choice to make; the others are busy, or free with hold as their only
feasible action. Here an agent's transition runs from one of its decisions to its next (Amato
et al., MacDec-POMDPs; Xiao, Tan and Amato 2022, asynchronous actor-critic with macro-actions):

- `deciders` are the robots that must choose now: free, with more than one feasible action
  (`CaveswarmParallelEnv.needs_decision`). Robots deciding at the same clock time are taken in
  ascending robot index (the documented tie order).
- `decide(i, action)` records robot i's choice. Once every robot deciding at this moment has
  chosen, their orders start together and the World runs, every other robot holding (a busy
  robot carries on; a free one with no choice holds for `hold_s`), until some robot has a
  choice again or the episode ends.
- `accrued[i]` is the reward robot i's share of the team reward has accrued since its last
  decision; `last_decision_t[i]` the clock then, so a decision's macro-action duration is
  `t - last_decision_t[i]`. `team_accrued` is the team reward since the last decision of any
  robot (the vector env's transition).

This is the bookkeeping both `CaveswarmAECEnv` (caveswarm.env.aec) and the decision vector env
(caveswarm.env.vector) stand on; it steps the World through the Parallel env's own
`_world_step`, so rewards, masks and observations are the Parallel env's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from caveswarm.env import spaces as sp
from caveswarm.env.parallel import CaveswarmParallelEnv
from caveswarm.errors import ConfigError
from caveswarm.sim.world import FAILED

# Decision envs run an episode to the mission's time limit unless asked otherwise: a limit on
# World steps would stop policies that decide often (random) earlier in mission time than
# others, and their returns would not compare.
NO_CYCLE_LIMIT = 10**9


def decision_parallel_env(scenario: Any, **kwargs: Any) -> CaveswarmParallelEnv:
    """The Parallel env a decision env stands on: discrete actions, Box observations, and no
    limit on World steps unless `max_cycles` is given (see `NO_CYCLE_LIMIT`)."""
    from caveswarm.env import parallel_env

    for opt, allowed in (("action_type", "discrete"), ("dict_obs", False)):
        if opt in kwargs and kwargs[opt] != allowed:
            raise ConfigError(opt, kwargs[opt], f"decision envs need {opt}={allowed!r}")
    if isinstance(scenario, CaveswarmParallelEnv):
        if kwargs:
            raise ConfigError("kwargs", sorted(kwargs), "give options or an env, not both")
        return scenario
    kwargs.setdefault("max_cycles", NO_CYCLE_LIMIT)  # (a variant's own limit too)
    return parallel_env(scenario, **kwargs)


class DecisionWorld:
    """One episode's decisions over a `CaveswarmParallelEnv` (see the module doc)."""

    def __init__(self, penv: CaveswarmParallelEnv):
        if penv.action_type != "discrete" or penv.dict_obs:
            raise ConfigError("action_type", penv.action_type, "decision envs need 'discrete'")
        self.penv = penv
        self.n = len(penv.possible_agents)
        self.world_steps = 0  # World steps over the env's life (a throughput figure)
        self.decisions = 0  # choices taken over the env's life

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        self.penv.reset(seed=seed)
        n = self.n
        self.accrued = np.zeros(n)
        self.team_accrued = 0.0
        self.last_decision_t = np.zeros(n)
        self.refused = np.zeros(n, bool)
        self.terminated = np.zeros(n, bool)
        self.truncated = np.zeros(n, bool)
        self.done = False
        self.complete = False
        self._pending = np.full(n, sp.HOLD, np.int64)
        self._obs: np.ndarray | None = self.penv._obs
        self.deciders: list[int] = []
        self._find_deciders()
        if not self.deciders and not self.done:
            self._run()

    @property
    def t(self) -> float:
        return float(self.penv.world.t)

    @property
    def mask(self) -> np.ndarray:
        """(N, N_ACTIONS) int8: the current masks (a busy robot's: hold alone)."""
        return self.penv._mask

    def observations(self) -> np.ndarray:
        """(N, OBS_DIM) float32, the team's observations now (computed once per World step;
        do not write to it)."""
        if self._obs is None:
            self._obs = self.penv.observer.observe(self.penv.world)
        return self._obs

    def decide(self, robot: int, action: int) -> None:
        """Robot `robot` (the first of `deciders`) chooses `action`; when it is the last to
        choose at this moment, the World runs to the next decision (see the module doc)."""
        if not self.deciders or robot != self.deciders[0]:
            raise ConfigError("robot", robot, f"must be the next decider ({self.deciders[:1]})")
        a = int(action)
        self.deciders.pop(0)
        ok = 0 <= a < sp.N_ACTIONS and self.penv._mask[robot, a] != 0
        self.refused[robot] = not ok
        self._pending[robot] = a if ok else sp.HOLD
        self.accrued[robot] = 0.0
        self.last_decision_t[robot] = self.t
        self.team_accrued = 0.0
        self.decisions += 1
        if not self.deciders:
            self._run()

    # -- the clock -------------------------------------------------------------------------
    def _find_deciders(self) -> None:
        # The mask of a busy, failed or choiceless robot is hold alone.
        self.deciders = np.flatnonzero(self.penv._mask.sum(axis=1) > 1).tolist()

    def _run(self) -> None:
        penv = self.penv
        world = penv.world
        while True:
            alive = world.status != FAILED
            choice = np.where(alive, self._pending, -1)
            orders, _ = penv.observer.decode_discrete(world, choice, penv._mask, penv._targets)
            team, _, newly_failed, complete, out_of_time = penv._world_step(orders)
            self.world_steps += 1
            self._obs = None
            self._pending[:] = sp.HOLD
            self.accrued[alive] += penv.rewards_tracker.shares(team, int(alive.sum()))
            self.team_accrued += team
            self.terminated |= newly_failed
            still = world.status != FAILED
            if complete or not still.any():
                self.terminated |= still
                self.done, self.complete = True, complete
            elif out_of_time:
                self.truncated |= still
                self.done = True
            if self.done:
                self.deciders = []
                return
            self._find_deciders()
            if self.deciders:
                return
