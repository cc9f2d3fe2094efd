"""MAPPO with TorchRL on the caveswarm Parallel env (torchrl 0.15 names: `Collector`,
`ClipPPOLoss(entropy_coeff=...)`), evaluated like experiments/train_ppo.py.

    python experiments/train_mappo_torchrl.py --variant straight_60m_5 --frames 12000 --out docs/img

A shared decentralised actor (`MultiAgentMLP`, centralized=False, share_params=True) with the
action mask applied (`MaskedCategorical`), and a centralised critic over every robot's
observation (MAPPO: Yu et al. 2022). TorchRL's PettingZoo wrapper steps the Parallel env, one
frame per World step (forced holds included: that is the Parallel env's transition), to the
mission's time limit. Writes `<out>/mappo_<variant>_curve.csv` (frames, episode team return),
`<out>/mappo_<variant>_eval.csv` (rows of experiments/rl_eval.py on the same 20 held-out seeds,
with the baselines of `<out>/baselines_<variant>.csv` when it exists), `<out>/mappo_<variant>.png`
and the markdown table on stdout.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import rl_eval


def make_env(variant: str, seed: int):
    from torchrl.envs import RewardSum, TransformedEnv
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from caveswarm.env import parallel_env
    from caveswarm.env.decisions import NO_CYCLE_LIMIT

    penv = parallel_env(variant, max_cycles=NO_CYCLE_LIMIT)  # episodes end at the time limit
    env = PettingZooWrapper(penv, use_mask=True, done_on_any=False, categorical_actions=True,
                            seed=seed)  # fmt: skip
    group = next(iter(env.group_map))
    return TransformedEnv(env, RewardSum(in_keys=[env.reward_key],
                                         out_keys=[(group, "episode_reward")])), group  # fmt: skip


REWARD_SCALE = 0.1  # training reward = team reward x this (the curve shows the team reward)


def train(
    variant: str,
    frames: int,
    seed: int,
    frames_per_batch: int = 1200,
    epochs: int = 4,
    minibatch: int = 400,
    lr: float = 2e-4,
):
    import torch
    from tensordict.nn import TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer
    from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    from torchrl.modules import MaskedCategorical, MultiAgentMLP, ProbabilisticActor
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    torch.manual_seed(seed)
    env, g = make_env(variant, seed)
    n = len(env.group_map[g])
    obs_dim = env.observation_spec[g, "observation"].shape[-1]
    n_act = env.full_action_spec[g, "action"].space.n
    actor_net = MultiAgentMLP(obs_dim, n_act, n, centralized=False, share_params=True,
                              depth=2, num_cells=64, activation_class=nn.Tanh)  # fmt: skip
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[(g, "observation")], out_keys=[(g, "logits")]),
        in_keys={"logits": (g, "logits"), "mask": (g, "action_mask")},
        out_keys=[(g, "action")],
        distribution_class=MaskedCategorical,
        return_log_prob=True,
        log_prob_key=(g, "sample_log_prob"),
    )
    critic_net = MultiAgentMLP(obs_dim, 1, n, centralized=True, share_params=True, depth=2,
                               num_cells=64, activation_class=nn.Tanh)  # fmt: skip
    critic = TensorDictModule(critic_net, in_keys=[(g, "observation")],
                              out_keys=[(g, "state_value")])  # fmt: skip
    collector = Collector(env, actor, frames_per_batch=frames_per_batch, total_frames=frames,
                          device="cpu")  # fmt: skip
    buffer = ReplayBuffer(storage=LazyTensorStorage(frames_per_batch),
                          sampler=SamplerWithoutReplacement(), batch_size=minibatch)  # fmt: skip
    loss = ClipPPOLoss(actor_network=actor, critic_network=critic, clip_epsilon=0.2,
                       entropy_coeff=0.01, normalize_advantage=True)  # fmt: skip
    loss.set_keys(reward=env.reward_key, action=(g, "action"),
                  sample_log_prob=(g, "sample_log_prob"), value=(g, "state_value"),
                  done=(g, "done"), terminated=(g, "terminated"))  # fmt: skip
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), lr)
    curve: list[tuple[int, float]] = []
    seen, t0 = 0, time.perf_counter()
    for td in collector:
        seen += td.numel()
        # Returns are ~60-90 over ~300 World steps: scaled down for the critic, whose gradient
        # would otherwise dominate the shared gradient-norm clip and starve the actor's.
        td.set(("next", g, "reward"), td.get(("next", g, "reward")) * REWARD_SCALE)
        with torch.no_grad():
            loss.value_estimator(td, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)  # fmt: skip
        buffer.extend(td.reshape(-1))
        for _ in range(epochs):
            for _ in range(frames_per_batch // minibatch):
                parts = loss(buffer.sample())
                total = parts["loss_objective"] + parts["loss_critic"] + parts["loss_entropy"]
                total.backward()
                torch.nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                optim.step()
                optim.zero_grad()
        collector.update_policy_weights_()
        done = td.get(("next", g, "done"))[..., 0, 0]  # share="team": agent 0's is the team's
        for r in td.get(("next", g, "episode_reward"))[..., 0, 0][done].tolist():
            curve.append((seen, float(r)))
        recent = np.mean([r for _, r in curve[-5:]]) if curve else float("nan")
        print(f"{seen} frames, {time.perf_counter() - t0:.0f} s, {len(curve)} episodes,"
              f" last 5 {recent:.1f}", flush=True)  # fmt: skip
    collector.shutdown()
    return actor_net, curve


def evaluate(variant: str, actor_net, seeds: list[int]) -> list[dict]:
    """Whole episodes through the Parallel env (rl_eval rows), actions sampled from the masked
    policy (what was trained)."""
    import torch

    from caveswarm.env import parallel_env
    from caveswarm.env.decisions import NO_CYCLE_LIMIT

    out = []
    for s in seeds:
        penv = parallel_env(variant, max_cycles=NO_CYCLE_LIMIT)
        obs, infos = penv.reset(seed=s)
        gen = torch.Generator().manual_seed(s)
        total, decisions = 0.0, 0
        while penv.agents:
            x = np.zeros((len(penv.possible_agents), obs[penv.agents[0]].shape[0]), np.float32)
            m = np.zeros((len(penv.possible_agents), 10), bool)
            for a in penv.agents:
                x[penv.agent_index[a]] = obs[a]
                m[penv.agent_index[a]] = infos[a]["action_mask"] != 0
            with torch.no_grad():
                logits = actor_net(torch.from_numpy(x)).masked_fill(~torch.from_numpy(m), -1e9)
            act = torch.multinomial(torch.softmax(logits, -1), 1, generator=gen)[:, 0].tolist()
            obs, rew, term, trunc, infos = penv.step(
                {a: act[penv.agent_index[a]] for a in penv.agents}
            )
            total += max(rew.values(), default=0.0)
            decisions += int((m.sum(axis=1) > 1).sum())  # agents that had a choice
        w = penv.world
        out.append(rl_eval.row("mappo", s, (total, float(w.t), 100.0 * w.delivered_fraction,
                                            decisions)))  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--frames", type=int, default=30_000, help="env steps to train on")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch", type=int, default=1200, help="frames per PPO update")
    ap.add_argument("--epochs", type=int, default=4, help="passes over each batch")
    ap.add_argument("--minibatch", type=int, default=400, help="frames per gradient step")
    ap.add_argument("--lr", type=float, default=2e-4)
    ap.add_argument("--eval-seeds", type=int, default=20, help="held-out seeds 10000, ...")
    ap.add_argument("--out", type=Path, default=Path("runs/mappo"))
    args = ap.parse_args()
    import torch
    from train_ppo import plot

    # One thread: torch's default pool makes these small networks several times slower here
    # (tiny batches: the threads mostly synchronise, and they compete with the env for cores).
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    actor_net, curve = train(args.variant, args.frames, args.seed, args.batch, args.epochs,
                             args.minibatch, args.lr)  # fmt: skip
    t_train = time.perf_counter() - t0
    seeds = rl_eval.held_out(args.eval_seeds)
    base = args.out / f"baselines_{args.variant}.csv"
    rows = [r for r in rl_eval.read_rows(base) if r["seed"] in seeds] if base.exists() else []
    rows += evaluate(args.variant, actor_net, seeds)
    stem = args.out / f"mappo_{args.variant}"
    with open(f"{stem}_curve.csv", "w") as f:
        f.write("frames,episode_team_return\n")
        f.writelines(f"{n},{r:.4f}\n" for n, r in curve)
    rl_eval.write_rows(Path(f"{stem}_eval.csv"), rows)
    plot(
        Path(f"{stem}.png"), curve, rows, f"TorchRL MAPPO on {args.variant}", "frames (World steps)"
    )
    print(f"trained {args.frames} frames in {t_train:.0f} s wall; {len(curve)} episodes")
    print(rl_eval.table(rows))


if __name__ == "__main__":
    main()
