"""Real RL clients on the caveswarm env: Stable-Baselines3 PPO through the decision vector env
(with its masked policy), TorchRL's PettingZooWrapper, and the scoring the learning table uses
(experiments/rl_eval.py). Skipped (with the reason) only when the libraries cannot be imported;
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


def test_every_baseline_plays_the_whole_mission():
    """The table compares policies over the same horizon: random and hold (every robot holds
    on the rim, 10 s a decision) both end at the mission's time limit, not at a step cap."""
    import rl_eval

    limit = 1800.0  # straight_60m_5's mission.time_limit_s
    ret, end_s, delivered, n = rl_eval.decision_episode(
        "straight_60m_5", 10_000, rl_eval.random_chooser(10_000)
    )
    assert end_s == pytest.approx(limit) and n > 200 and ret > 0 and delivered > 0
    ret, end_s, delivered, n = rl_eval.decision_episode("straight_60m_5", 10_000, lambda o, i: 0)
    assert end_s == pytest.approx(limit) and ret == 0.0 and delivered == 0.0


def test_paired_comparison_matches_scipy():
    import rl_eval
    from scipy import stats

    rng = np.random.default_rng(0)
    a = rng.normal(10, 2, 20)
    b = a - 1 + rng.normal(0, 0.5, 20)
    mean, half, p = rl_eval.paired(a, b)
    d = a - b
    assert mean == pytest.approx(d.mean())
    lo, hi = stats.t.interval(0.95, 19, loc=d.mean(), scale=stats.sem(d))
    assert half == pytest.approx((hi - lo) / 2)
    assert p == pytest.approx(stats.ttest_rel(a, b).pvalue)
    assert rl_eval.paired(a, a) == (0.0, 0.0, 1.0)


def test_masked_policy_never_picks_an_infeasible_action():
    """The PPO policy of experiments/train_ppo.py sees the decider's mask: an untrained one,
    sampled on the real vector env, is never refused."""
    _need("torch", "stable_baselines3")
    import torch
    from stable_baselines3 import PPO
    from train_ppo import mask_obs_wrapper, masked_policy_class

    from caveswarm.env.vector import DecisionVecEnv

    torch.set_num_threads(1)
    vec = mask_obs_wrapper(DecisionVecEnv("straight_60m_5", num_envs=2, seed=0))
    model = PPO(masked_policy_class(), vec, n_steps=16, batch_size=16, device="cpu", seed=0)
    obs = vec.reset()
    for _ in range(60):
        actions, _ = model.predict(obs, deterministic=False)
        assert np.all(obs[np.arange(2), 20 + actions] == 1)  # the mask bit of the choice
        obs, _, _, infos = vec.step(actions)
        assert not any(i["refused"] for i in infos)
    vec.close()


@pytest.mark.slow
def test_sb3_ppo_trains_on_decisions_and_plays_whole_missions():
    """PPO through the decision vector env on the small straight tube: episodes finish during
    training, and the trained policy plays a held-out mission to its time limit. (Whether it
    beats random and reaches the scripted team is what experiments/train_ppo.py measures on
    20 seeds; docs/env.md has the table.)"""
    _need("torch", "stable_baselines3")
    import rl_eval
    import torch
    from train_ppo import chooser, train

    torch.set_num_threads(1)
    model, curve = train("straight_60m_5", 4_000, seed=0, n_envs=8, overrides={})
    assert curve, "no episode finished during training"
    assert all(np.isfinite(r) for _, r in curve)
    ret, end_s, _, _ = rl_eval.decision_episode("straight_60m_5", 10_000, chooser(model, 10_000))
    assert end_s == pytest.approx(1800.0) and np.isfinite(ret)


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


@pytest.mark.slow
def test_torchrl_mappo_trains_and_plays_whole_missions():
    """experiments/train_mappo_torchrl.py for one batch: an episode finishes (episodes run to
    the mission's time limit, no step cap), and the actor plays a held-out mission to its end."""
    _need("torch", "torchrl")
    import torch
    from train_mappo_torchrl import evaluate, train

    torch.set_num_threads(1)
    actor_net, curve = train("straight_60m_5", 600, seed=0, frames_per_batch=600, minibatch=200)
    assert curve and all(np.isfinite(r) for _, r in curve)
    (row,) = evaluate("straight_60m_5", actor_net, [10_000])
    assert row["end_s"] == pytest.approx(1800.0) and row["decisions"] > 0
