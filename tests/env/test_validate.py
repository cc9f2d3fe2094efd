"""The env's boundary (caveswarm/env/validate.py): bad options, seeds and actions are one
`ConfigError` each, never a numpy error, a truncation or a silent drop; and Gymnasium's own
env checker passes on every variant, through a one-agent view of the team."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from caveswarm.env import VARIANTS, parallel_env
from caveswarm.errors import ConfigError
from caveswarm.sim.world import WorldOptions

SMALL = "straight_60m_5"


@pytest.fixture(scope="module")
def discrete():
    env = parallel_env(SMALL)
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def box():
    env = parallel_env(SMALL, action_type="box")
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"tick_s": -5}, "tick_s"),
        ({"tick_s": math.nan}, "tick_s"),
        ({"tick_s": math.inf}, "tick_s"),
        ({"tick_s": "10"}, "tick_s"),
        ({"hold_s": 0}, "hold_s"),
        ({"hold_s": math.nan}, "hold_s"),
        ({"world_options": "x"}, "world_options"),
        ({"world_options": WorldOptions(idle_tick_s=-1.0)}, "world_options.idle_tick_s"),
        ({"world_options": WorldOptions(descent_mode="jump")}, "world_options.descent_mode"),
        ({"reward": {"delivered": "x"}}, "reward.delivered"),
        ({"reward": {"delivered": math.nan}}, "reward.delivered"),
        ({"reward": {"bonus": 1.0}}, "reward.bonus"),
        ({"reward": "team"}, "reward"),
        ({"overrides": [1]}, "overrides"),
        ({"overrides": {1: 2}}, "overrides"),
        ({"overrides": {"team.n_robots": 2}}, "team.n_robots"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"max_cycles": 1.5}, "max_cycles"),
        ({"max_cycles": True}, "max_cycles"),
    ],
)
def test_bad_options_are_one_config_error(kw, field):
    with pytest.raises(ConfigError) as err:
        parallel_env(SMALL, **kw)
    assert err.value.field == field and "\n" not in str(err.value)


@pytest.mark.parametrize("seed", [-1, "abc", 1.5, True, 2**63, np.float64(3.0)])
def test_bad_reset_seeds(discrete, seed):
    with pytest.raises(ConfigError, match="reset.seed"):
        discrete.reset(seed=seed)


def test_reset_accepts_numpy_seeds_and_refuses_bad_options(discrete):
    a, _ = discrete.reset(seed=np.int64(3))
    b, _ = discrete.reset(seed=3)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(ConfigError, match="reset.options"):
        discrete.reset(seed=0, options="fast")


@pytest.mark.parametrize("act", [9.99, 3.0, -1, 10, "1", True, np.array([1.0]), [1, 2]])
def test_bad_discrete_actions(discrete, act):
    discrete.reset(seed=0)
    with pytest.raises(ConfigError, match=r"actions\['robot_0'\]"):
        discrete.step({"robot_0": act})


def test_discrete_actions_of_every_integer_kind_and_unknown_agents(discrete):
    discrete.reset(seed=0)
    for act in (0, np.int64(0), np.array([0]), np.array(0, np.int32), None):
        _, _, _, _, infos = discrete.step({"robot_0": act})
        assert infos["robot_0"]["refused"] is False
    with pytest.raises(ConfigError, match="unknown agent"):
        discrete.step({"robot_99": 0})
    with pytest.raises(ConfigError, match="actions"):
        discrete.step([0, 0, 0])


@pytest.mark.parametrize(
    "act", [[math.nan, 0, 0], [0, math.inf, 0], [2.0, 0, 0], [0.1, 0.2], "abc", [[0, 0, 0, 0]]]
)
def test_bad_box_actions(box, act):
    box.reset(seed=0)
    with pytest.raises(ConfigError, match=r"actions\['robot_0'\]"):
        box.step({"robot_0": np.asarray(act) if not isinstance(act, str) else act})


def test_box_actions_inside_the_box_are_taken(box):
    box.reset(seed=0)
    box.step({a: np.array([1.0, -1.0, -1.0], np.float32) for a in box.agents})


def test_fixed_tick_infos_are_finite():
    env = parallel_env(SMALL, tick_s=20.0)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _, _, infos = env.step({a: 0 for a in env.agents})
        for info in infos.values():
            assert all(np.isfinite(v).all() for v in info.values())
            assert info["dt_s"] == pytest.approx(20.0)


class OneAgent(gym.Env):
    """Agent robot_0 of a variant as a Gymnasium env (teammates hold), for `check_env`."""

    def __init__(self, variant: str, **kw):
        self.penv = parallel_env(variant, max_cycles=8, **kw)
        self.agent = self.penv.possible_agents[0]
        self.observation_space = self.penv.observation_space(self.agent)
        self.action_space = self.penv.action_space(self.agent)
        self._last = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, infos = self.penv.reset(seed=seed, options=options)
        self._last = obs[self.agent]
        return obs[self.agent], infos[self.agent]

    def step(self, action):
        hold = self.penv.action_space(self.agent).sample() * 0
        acts = {a: hold for a in self.penv.agents}
        acts[self.agent] = action
        obs, rew, term, trunc, infos = self.penv.step(acts)
        if self.agent in obs:
            self._last = obs[self.agent]
        return (self._last, float(rew.get(self.agent, 0.0)), bool(term.get(self.agent, True)),
                bool(trunc.get(self.agent, False)), infos.get(self.agent, {}))  # fmt: skip


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_gymnasium_env_checker(variant):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # the checker's complaints are warnings
        warnings.filterwarnings("ignore", category=UserWarning, message=".*render.*")
        check_env(OneAgent(variant), skip_render_check=True)


@pytest.mark.parametrize("kw", [{"action_type": "box"}, {"tick_s": 20.0}])
def test_gymnasium_env_checker_with_options(kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        warnings.filterwarnings("ignore", category=UserWarning, message=".*render.*")
        check_env(OneAgent(SMALL, **kw), skip_render_check=True)
