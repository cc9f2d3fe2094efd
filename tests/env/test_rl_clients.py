"""Real RL clients on the caveswarm env: Stable-Baselines3 PPO through the decision vector env,
and TorchRL's PettingZooWrapper. Skipped (with the reason) only when the libraries cannot be
imported; install them with the `rl` extra (torch pinned to the CPU build)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))


def _need(*mods):
    for m in mods:
        pytest.importorskip(m, reason=f"{m} not installed (pip install -e '.[rl]')")


@pytest.mark.slow
def test_sb3_ppo_trains_on_decisions_and_plays_whole_missions():
    """PPO through the decision vector env on the small straight tube: episodes finish during
    training, and the trained policy plays held-out missions to their time limit like the
    random team it is compared with. (Whether it beats random is what
    experiments/train_ppo.py measures on 20 seeds; docs/env.md has the table: at 30 k decisions
    it does not yet, significantly.)"""
    _need("torch", "stable_baselines3")
    import torch
    from train_ppo import decision_return, random_chooser, train

    from caveswarm.env.vector import DecisionEnv

    torch.set_num_threads(1)
    model, curve = train("straight_60m_5", 4_000, seed=0, n_envs=8)
    assert curve, "no episode finished during training"
    assert all(np.isfinite(r) for _, r in curve)
    env = DecisionEnv("straight_60m_5")
    obs, info = env.reset(seed=10_000)
    done = False
    while not done:
        action = int(model.predict(obs, deterministic=False)[0])
        assert env.action_space.contains(action)
        obs, r, term, trunc, info = env.step(action)
        done = term or trunc
    world = env.core.penv.world
    assert world.t == pytest.approx(world.scenario.mission.time_limit_s) or term
    rnd = decision_return("straight_60m_5", 10_000, random_chooser(10_000))
    assert np.isfinite(rnd) and rnd > 0


def test_torchrl_wrapper_specs_and_rollout():
    _need("torch", "torchrl")
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    from caveswarm.env import parallel_env

    penv = parallel_env("straight_60m_5", max_cycles=30)
    env = PettingZooWrapper(
        penv, use_mask=True, done_on_any=False, categorical_actions=True, seed=0
    )
    check_env_specs(env)
    td = env.rollout(20)
    assert td.batch_size[0] >= 1
    group = next(iter(env.group_map))
    obs = td[group, "observation"]
    assert obs.shape[-1] == 20 and obs.dtype.is_floating_point
    assert ("next", group, "reward") in td.keys(True)
    env.close()
