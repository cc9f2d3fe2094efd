"""Real RL clients on the caveswarm env: Stable-Baselines3 PPO through SuperSuit, and TorchRL's
PettingZooWrapper. Skipped (with the reason) only when the libraries cannot be imported;
install them with the `rl` extra (torch pinned to the CPU build)."""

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
def test_sb3_ppo_beats_random():
    """About a minute and a half of PPO on the small straight tube; the learned (sampled)
    policy's mean team return on held-out seeds beats uniformly random macro-actions."""
    _need("torch", "stable_baselines3", "supersuit")
    import torch
    from train_ppo import random_actor, team_return, train

    torch.manual_seed(0)
    model, curve = train("straight_60m_5", 10_000, seed=0)
    assert curve, "no episode finished during training"

    def sampled(obs, infos, penv):  # the policy PPO trained: sampled actions
        return {a: int(model.predict(o, deterministic=False)[0]) for a, o in obs.items()}

    seeds = [1000, 1001, 1002]
    ppo = np.mean([team_return("straight_60m_5", sampled, s) for s in seeds])
    rnd = np.mean([team_return("straight_60m_5", random_actor(s), s) for s in seeds])
    print(f"team return on held-out seeds: PPO {ppo:.1f}, random {rnd:.1f}")
    assert ppo > 1.25 * rnd + 2.0, (ppo, rnd)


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
