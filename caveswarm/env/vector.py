"""Decision-level envs for parameter-shared learners: one sample per decision.

`DecisionEnv` is one World as a single-agent Gymnasium env whose agent is "the robot deciding
now": `reset` and `step` return the observation of the next robot with a choice (ties in
ascending robot index, as in `CaveswarmAECEnv`), and `step(action)` is that robot's choice. A
transition runs from one decision in the World to the next one (of whichever robot):

- reward: the team reward accrued in between (`DecisionWorld.team_accrued`), so the
  discounted return from a decision is the team's return-to-go, counted in decisions;
- `info["tau_s"]`: the mission time (s) in between, for learners that discount by
  gamma ** tau; `info["robot"]` the robot that decides next, `info["action_mask"]` its mask
  (int8), `info["refused"]` whether the action just taken was outside its mask (it became a
  hold);
- terminated when the mission completes (or every robot has failed), truncated at the mission's
  time limit. Robots with no choice are never asked.

`DecisionVecEnv` is B such worlds as one Stable-Baselines3 `VecEnv`: slot k is the next
deciding robot of world k. `step` takes B actions, one per world, and returns B
transitions; a world whose episode ended is reset at once (SB3's convention: the last
observation is in `infos[k]["terminal_observation"]`). World k is seeded `seed + k` at the
first reset and from its own stream after. `action_masks()` gives the (B, N_ACTIONS) masks for
maskable learners.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from caveswarm.env import spaces as sp
from caveswarm.env.decisions import DecisionWorld, decision_parallel_env


class DecisionEnv(gym.Env):
    """One World, one decision per step (see the module doc). Arguments as `parallel_env`."""

    metadata = {"render_modes": ["ansi", "rgb_array"]}

    def __init__(self, scenario: Any = "paper_250m_11", **kwargs: Any):
        penv = decision_parallel_env(scenario, **kwargs)
        self.core = DecisionWorld(penv)
        self.render_mode = penv.render_mode
        self.observation_space = sp.observation_box()
        self.action_space = sp.discrete_action_space()
        self._t_last = 0.0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.core.reset(seed=seed)
        self._t_last = self.core.t
        return self._obs(), self._info(False)

    def step(self, action: Any):
        core = self.core
        if core.done:
            raise gym.error.ResetNeeded("the episode is over: call reset()")
        robot = core.deciders[0]
        core.decide(robot, int(np.asarray(action).reshape(-1)[0]))
        refused = bool(core.refused[robot])
        reward = float(core.team_accrued)
        terminated = core.done and (core.complete or bool(core.terminated.all()))
        truncated = core.done and not terminated
        return self._obs(), reward, terminated, truncated, self._info(refused)

    def _obs(self) -> np.ndarray:
        core = self.core
        if core.done:  # the last decider's view of the end
            return core.observations()[self._last_robot].copy()
        self._last_robot = core.deciders[0]
        return core.observations()[self._last_robot].copy()

    def _info(self, refused: bool) -> dict[str, Any]:
        core = self.core
        t = core.t
        tau, self._t_last = t - self._t_last, t
        robot = core.deciders[0] if core.deciders else -1
        mask = core.mask[robot].copy() if robot >= 0 else np.eye(sp.N_ACTIONS, dtype=np.int8)[0]
        return {"robot": robot, "t_s": t, "tau_s": tau, "refused": refused, "action_mask": mask,
                "delivered_fraction": float(core.penv.world.delivered_fraction)}  # fmt: skip

    def action_masks(self) -> np.ndarray:
        core = self.core
        if not core.deciders:
            return np.eye(sp.N_ACTIONS, dtype=bool)[0]
        return core.mask[core.deciders[0]] != 0

    def render(self):
        return self.core.penv.render()

    def close(self) -> None:
        self.core.penv.close()


def _vec_env_base():
    from stable_baselines3.common.vec_env import VecEnv  # the `rl` extra

    return VecEnv


class DecisionVecEnv(_vec_env_base()):
    """B worlds, slot k the next deciding robot of world k (see the module doc).

    Args:
        scenario: as `parallel_env` (a variant name, scenario name/path or `Scenario`).
        num_envs: B, the number of worlds.
        seed: world k's first episode has seed `seed + k`.
        **kwargs: options and overrides for `parallel_env`.
    """

    def __init__(self, scenario: Any = "paper_250m_11", num_envs: int = 8, seed: int = 0,
                 **kwargs: Any):  # fmt: skip
        from caveswarm.errors import ConfigError

        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ConfigError("num_envs", num_envs, "must be a whole number >= 1")
        self.envs = [DecisionEnv(scenario, **kwargs) for _ in range(num_envs)]
        super().__init__(num_envs, self.envs[0].observation_space, self.envs[0].action_space)
        self._seeds = [seed + k for k in range(num_envs)]
        self._actions: np.ndarray | None = None

    @property
    def decisions(self) -> int:
        """Choices taken over the env's life, all worlds."""
        return sum(e.core.decisions for e in self.envs)

    @property
    def world_steps(self) -> int:
        return sum(e.core.world_steps for e in self.envs)

    def reset(self) -> np.ndarray:
        obs = np.empty((self.num_envs, sp.OBS_DIM), np.float32)
        self.reset_infos = []
        for k, env in enumerate(self.envs):
            obs[k], info = env.reset(seed=self._seeds[k])
            self.reset_infos.append(info)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs = np.empty((self.num_envs, sp.OBS_DIM), np.float32)
        rew = np.empty(self.num_envs, np.float32)
        done = np.zeros(self.num_envs, bool)
        infos = []
        for k, env in enumerate(self.envs):
            o, r, term, trunc, info = env.step(int(self._actions[k]))
            if term or trunc:
                done[k] = True
                info["terminal_observation"] = o
                info["TimeLimit.truncated"] = trunc and not term
                o, _ = env.reset()
            obs[k], rew[k] = o, r
            infos.append(info)
        return obs, rew, done, infos

    def action_masks(self) -> np.ndarray:
        return np.stack([e.action_masks() for e in self.envs])

    def close(self) -> None:
        for e in self.envs:
            e.close()

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in self._get_indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        return [getattr(self.envs[i], method_name)(*args, **kwargs)
                for i in self._get_indices(indices)]  # fmt: skip

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [isinstance(self.envs[i], wrapper_class) for i in self._get_indices(indices)]
