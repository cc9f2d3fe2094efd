"""The decision-level envs: the AEC env's turns follow the event clock, rewards accrue over an
agent's macro-action, transitions carry their duration, and the vector env's slots are the
worlds' next deciders; each passes its library's checker."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test

from caveswarm.env.aec import CaveswarmAECEnv
from caveswarm.env.decisions import DecisionWorld, decision_parallel_env
from caveswarm.env.vector import DecisionEnv, DecisionVecEnv
from caveswarm.errors import ConfigError

SMALL = "straight_60m_5"  # weights: imaged 0.5, delivered 1.0, nothing else


def _masked_choice(rng, mask):
    return int(rng.choice(np.flatnonzero(mask)))


def test_aec_passes_pettingzoo_api_test():
    api_test(CaveswarmAECEnv(SMALL), num_cycles=200)


def test_aec_turns_follow_the_event_clock_and_rewards_accrue_over_macro_actions():
    env = CaveswarmAECEnv(SMALL)
    env.reset(seed=4)
    core = env.core
    rng = np.random.default_rng(1)
    last_turn_t = dict.fromkeys(env.possible_agents, 0.0)
    total = dict.fromkeys(env.possible_agents, 0.0)
    prev = (-1.0, -1)  # (clock, robot) of the previous turn
    turns = 0
    for agent in env.agent_iter():
        obs, rew, term, trunc, info = env.last()
        total[agent] += rew
        if term or trunc:
            env.step(None)
            continue
        i = core.penv.agent_index[agent]
        world = core.penv.world
        # The selected robot is free with a real choice; ties go in ascending robot index.
        assert world.free[i] and info["action_mask"].sum() > 1 and info["needs_decision"]
        assert (world.t, i) > prev
        prev = (world.t, i)
        assert info["tau_s"] == pytest.approx(world.t - last_turn_t[agent])
        assert np.array_equal(obs, core.penv.observer.observe(world)[i])
        last_turn_t[agent] = world.t
        env.step(_masked_choice(rng, info["action_mask"]))
        turns += 1
    assert turns > 20 and core.done
    # share="team": every agent's rewards over the episode add up to the team's return.
    world = core.penv.world
    target = world.target_area_m2
    team_return = 100 * world.delivered_fraction + 50 * core.penv.observer.imaged_area_m2 / target
    for agent in env.possible_agents:
        assert total[agent] == pytest.approx(team_return, rel=1e-9, abs=1e-9)


def test_decision_env_passes_gymnasium_and_sb3_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(DecisionEnv(SMALL), skip_render_check=True)
    sb3_check_env(DecisionEnv(SMALL))


def test_decision_env_returns_the_team_return_with_durations():
    env = DecisionEnv(SMALL)
    obs, info = env.reset(seed=2)
    rng = np.random.default_rng(0)
    ret = tau = 0.0
    while True:
        assert info["action_mask"].sum() > 1
        obs, r, term, trunc, info = env.step(_masked_choice(rng, info["action_mask"]))
        ret += r
        tau += info["tau_s"]
        assert env.observation_space.contains(obs)
        if term or trunc:
            break
    core = env.core
    world = core.penv.world
    assert trunc and world.t == pytest.approx(world.scenario.mission.time_limit_s)
    assert tau == pytest.approx(world.t)  # the durations cover the whole mission clock
    team = 100 * world.delivered_fraction + 50 * core.penv.observer.imaged_area_m2 / (
        world.target_area_m2
    )
    assert ret == pytest.approx(team, abs=1e-6)


def test_vector_env_slots_are_the_worlds_next_deciders():
    vec = DecisionVecEnv(SMALL, num_envs=3, seed=7)
    singles = [DecisionEnv(SMALL) for _ in range(3)]
    obs = vec.reset()
    ref = [s.reset(seed=7 + k)[0] for k, s in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(ref))
    rng = np.random.default_rng(3)
    for _ in range(40):
        masks = vec.action_masks()
        acts = np.array([_masked_choice(rng, m) for m in masks])
        obs, rew, done, infos = vec.step(acts)
        for k, s in enumerate(singles):
            o, r, term, trunc, info = s.step(acts[k])
            assert not (term or trunc) and not done[k]
            np.testing.assert_array_equal(obs[k], o)
            assert rew[k] == pytest.approx(r, rel=1e-6)
            assert infos[k]["robot"] == info["robot"]
    assert vec.decisions == 3 * 40


def test_vector_env_resets_a_finished_world_at_once():
    vec = DecisionVecEnv(SMALL, num_envs=2, seed=0, overrides={"mission.time_limit_s": 300.0})
    vec.reset()
    seen = 0
    for _ in range(200):
        obs, rew, done, infos = vec.step(np.zeros(2, np.int64))  # hold: always feasible
        for k in np.flatnonzero(done):
            assert "terminal_observation" in infos[k] and infos[k]["TimeLimit.truncated"]
            seen += 1
        if seen >= 2:
            break
    assert seen >= 2


def test_decision_envs_refuse_box_actions_and_wrong_deciders():
    with pytest.raises(ConfigError, match="action_type"):
        DecisionEnv(SMALL, action_type="box")
    core = DecisionWorld(decision_parallel_env(SMALL))
    core.reset(seed=0)
    with pytest.raises(ConfigError, match="next decider"):
        core.decide(core.deciders[0] + 1, 0)
