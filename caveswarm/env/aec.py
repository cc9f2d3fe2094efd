"""`CaveswarmAECEnv`: a native PettingZoo AEC env whose turns follow the event clock.

`agent_selection` is the robot whose macro-action ended and that now has a choice (free, with
more than one feasible action); robots with a choice at the same clock time take their turns in
ascending robot index, and their orders start together once the last of them has chosen. A
robot with no choice is never selected: it holds (or carries on) by itself. So one `step` is
one decision, and an agent's transition runs from one of its turns to its next (a MacDec-POMDP
transition, see caveswarm.env.decisions and docs/env.md):

- `last()` gives the selected agent's observation now and its reward accrued since its
  previous turn (its share of the team reward over its macro-action and any holds after it:
  PettingZoo's `_cumulative_rewards`);
- `infos[agent]` (current for the selected agent and for agents that just left) has `tau_s`,
  the duration (s) of that transition, so that a learner can discount by gamma ** tau;
  `t_s` (mission clock, s), `refused` (its last action was outside its mask and became a
  hold), `action_mask` (int8) and `needs_decision` (True for the selected agent).

A robot that fails is terminated (and gets its dead step, as PettingZoo wants); every agent
terminates when the mission completes and is truncated at its time limit (no limit on World
steps unless `max_cycles` is given).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import AECEnv

from caveswarm.env.decisions import DecisionWorld, decision_parallel_env


class CaveswarmAECEnv(AECEnv):
    """The caveswarm team, one decision per `step` (see the module doc).

    Args:
        scenario: a variant name, a scenario name/path or a `Scenario` (as `parallel_env`),
            or a `CaveswarmParallelEnv` (discrete actions, Box observations) to stand on.
        **kwargs: options and overrides for `parallel_env` (`max_cycles` defaults to no limit).
    """

    metadata = {"name": "caveswarm_aec_v0", "render_modes": ["ansi", "rgb_array"],
                "is_parallelizable": False}  # fmt: skip

    def __init__(self, scenario: Any = "paper_250m_11", **kwargs: Any):
        super().__init__()
        penv = decision_parallel_env(scenario, **kwargs)
        self.core = DecisionWorld(penv)
        self.render_mode = penv.render_mode
        self.possible_agents = list(penv.possible_agents)
        self.observation_spaces = penv.observation_spaces
        self.action_spaces = penv.action_spaces
        self.agents: list[str] = []

    def observation_space(self, agent: str):
        return self.observation_spaces[agent]

    def action_space(self, agent: str):
        return self.action_spaces[agent]

    def observe(self, agent: str) -> np.ndarray:
        return self.core.observations()[self.core.penv.agent_index[agent]].copy()

    def state(self) -> np.ndarray:
        return self.core.observations().reshape(-1).copy()

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        core = self.core
        core.reset(seed=seed)
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos = {a: self._info(i) for i, a in enumerate(self.agents)}
        self._select()

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        core = self.core
        i = core.penv.agent_index[agent]
        before = core.accrued.copy()
        before[i] = 0.0
        core.decide(i, 0 if action is None else action)
        self._cumulative_rewards[agent] = 0.0
        gained = (core.accrued - before).tolist()
        self.rewards = {a: gained[core.penv.agent_index[a]] for a in self.agents}
        self._accumulate_rewards()
        for a in self.agents:
            j = core.penv.agent_index[a]
            if core.terminated[j] or core.truncated[j]:
                self.terminations[a] = bool(core.terminated[j])
                self.truncations[a] = bool(core.truncated[j])
                self.infos[a] = self._info(j)
        self._select()

    def _select(self) -> None:
        """The next decider (its infos brought up to date), or a dead agent to step first."""
        core = self.core
        if core.deciders:
            i = core.deciders[0]
            self.agent_selection = self.possible_agents[i]
            self.infos[self.agent_selection] = self._info(i, selected=True)
        elif self.agents:
            self.agent_selection = self.agents[0]
        self._deads_step_first()

    def _info(self, i: int, selected: bool = False) -> dict[str, Any]:
        core = self.core
        t = core.t
        return {
            "t_s": t,
            "tau_s": t - float(core.last_decision_t[i]),
            "refused": bool(core.refused[i]),
            "needs_decision": selected,
            "action_mask": core.mask[i].copy(),
            "mission_complete": core.complete,
            "delivered_fraction": float(core.penv.world.delivered_fraction),
        }

    def render(self):
        return self.core.penv.render()

    def close(self) -> None:
        self.core.penv.close()
