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
def test_sb3_ppo_on_decisions_beats_random():
    """PPO through the decision vector env on the small straight tube; the learned (sampled)
    policy's mean team return over whole missions on held-out seeds beats a uniform draw over
    each decider's feasible actions."""
    _need("torch", "stable_baselines3")
    import torch
    from train_ppo import decision_return, random_chooser, train

    torch.set_num_threads(1)
    model, curve = train("straight_60m_5", 10_000, seed=0, n_envs=8)
    assert curve, "no episode finished during training"

    def sampled(obs, info):  # the policy PPO trained: sampled actions
        return int(model.predict(obs, deterministic=False)[0])

    seeds = [10_000, 10_001, 10_002]
    ppo = np.mean([decision_return("straight_60m_5", s, sampled) for s in seeds])
    rnd = np.mean([decision_return("straight_60m_5", s, random_chooser(s)) for s in seeds])
    print(f"team return on held-out seeds: PPO {ppo:.1f}, random {rnd:.1f}")
    assert ppo > rnd, (ppo, rnd)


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
