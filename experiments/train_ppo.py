"""Train Stable-Baselines3 PPO on caveswarm's decisions, evaluate it against the scripted team and
random on the same held-out seeds, and write the learning curve and the table.

    python experiments/rl_eval.py --variant straight_60m_5 --out docs/img     # baselines, once
    python experiments/train_ppo.py --variant straight_60m_5 --timesteps 150000 --out docs/img

Training goes through the decision vector env (`DecisionVecEnv`): one policy shared by every
robot (parameter sharing), one sample per decision (a robot with a choice), B worlds per call.
The transition of slot k runs from one decision in world k to the next, its reward the team
reward accrued in between (docs/env.md, "Decision-level envs").

The policy sees the action mask: `MaskObs` appends the decider's mask (10 x 0/1) to its
observation and `MaskedPolicy` sets the logits of infeasible actions to -1e8 (what sb3-contrib's
MaskablePPO does, without that package). Unmasked, about a third of the samples of a near-uniform
policy are infeasible actions the env turns into holds: training signal spent on nothing.

Writes `<out>/ppo_<task>_curve.csv` (decisions, episode team return of the training episodes),
`<out>/ppo_<task>_eval.csv` (rows of experiments/rl_eval.py, every policy on the held-out
seeds), `<out>/ppo_<task>.png`, and the markdown table on stdout. Every policy plays whole
missions (no limit on World steps), and the table shows the mission clock at the end.
Needs the `rl` extra (torch CPU, stable-baselines3).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import rl_eval

N_ACTIONS = 10  # caveswarm.env.spaces.N_ACTIONS


def one_thread() -> None:
    # Torch's default thread pool (one thread per core) makes these small MLPs 3-6x slower on
    # this kind of machine: the batches are tiny, so the threads spend their time in
    # synchronisation, and they fight the env (which runs in the same process) for the cores.
    import torch

    torch.set_num_threads(1)


def masked_policy_class():
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    class MaskedPolicy(ActorCriticPolicy):
        """An actor-critic whose last N_ACTIONS inputs are the action mask: infeasible actions
        get probability 0 (their logits -1e8) in sampling, log-probabilities and entropy."""

        _mask = None

        def _get_action_dist_from_latent(self, latent_pi):
            logits = self.action_net(latent_pi).masked_fill(~self._mask, -1e8)
            return self.action_dist.proba_distribution(action_logits=logits)

        def _see(self, obs):
            self._mask = obs[..., -N_ACTIONS:] > 0.5

        def forward(self, obs, deterministic=False):
            self._see(obs)
            return super().forward(obs, deterministic)

        def evaluate_actions(self, obs, actions):
            self._see(obs)
            return super().evaluate_actions(obs, actions)

        def get_distribution(self, obs):
            self._see(obs)
            return super().get_distribution(obs)

    del torch
    return MaskedPolicy


def mask_obs_wrapper(venv):
    """The vec env with each slot's action mask appended to its observation."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecEnvWrapper

    hold_only = np.eye(N_ACTIONS, dtype=np.float32)[0]

    class MaskObs(VecEnvWrapper):
        def __init__(self, venv):
            low = np.concatenate([venv.observation_space.low, np.zeros(N_ACTIONS, np.float32)])
            high = np.concatenate([venv.observation_space.high, np.ones(N_ACTIONS, np.float32)])
            super().__init__(venv, observation_space=gym.spaces.Box(low, high, dtype=np.float32))

        def _with_mask(self, obs):
            return np.concatenate([obs, self.venv.action_masks().astype(np.float32)], axis=1)

        def reset(self):
            return self._with_mask(self.venv.reset())

        def step_wait(self):
            obs, rew, done, infos = self.venv.step_wait()
            for info in infos:  # the end of an episode: no decider, hold alone
                if "terminal_observation" in info:
                    info["terminal_observation"] = np.concatenate(
                        [info["terminal_observation"], hold_only]
                    )
            return self._with_mask(obs), rew, done, infos

    return MaskObs(venv)


def train(variant: str, timesteps: int, seed: int, n_envs: int, overrides: dict):
    """A PPO model trained for `timesteps` decisions, and its (decisions, return) curve."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from caveswarm.env.vector import DecisionVecEnv

    curve: list[tuple[int, float]] = []
    t0 = time.perf_counter()

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    curve.append((self.num_timesteps, float(info["episode"]["r"])))
                    if len(curve) % 10 == 0:  # progress, for long runs
                        recent = np.mean([r for _, r in curve[-10:]])
                        print(
                            f"{self.num_timesteps} decisions, {time.perf_counter() - t0:.0f} s,"
                            f" last 10 episodes {recent:.1f}",
                            flush=True,
                        )
            return True

    vec = VecMonitor(mask_obs_wrapper(DecisionVecEnv(variant, num_envs=n_envs, seed=seed,
                                                     **overrides)))  # fmt: skip
    # Returns are ~100 per episode over ~300 decisions: scale the rewards for the critic
    # (observations are already in [-2, 2] and are left alone; the mask must stay 0/1).
    vec = VecNormalize(vec, norm_obs=False, norm_reward=True, gamma=0.995)
    model = PPO(masked_policy_class(), vec, n_steps=128, batch_size=256, n_epochs=10,
                learning_rate=5e-4, gamma=0.995, gae_lambda=0.95, ent_coef=0.01, seed=seed,
                verbose=0, device="cpu")  # fmt: skip
    # SB3's default logger makes an empty folder in the temp dir on every learn().
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=timesteps, callback=Curve())
    vec.close()
    return model, curve


def chooser(model, seed: int):
    """The trained policy, sampled (its stochastic policy is what was trained), torch's
    sampling seeded per episode."""
    import torch

    torch.manual_seed(seed)

    def choose(obs, info):
        x = np.concatenate([obs, info["action_mask"].astype(np.float32)])
        return int(model.predict(x, deterministic=False)[0])

    return choose


def plot(path: Path, curve, rows, title: str, xlabel: str = "decisions") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ret = rl_eval.by_policy(rows)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw={"width_ratios": [2, 1]})
    if curve:
        x, y = np.array(curve, float).T
        a.plot(x, y, ".", ms=3, alpha=0.3, label="training episodes")
        k = max(5, len(y) // 25) if len(y) >= 10 else 1  # the running mean's window
        a.plot(x[k - 1 :], np.convolve(y, np.ones(k) / k, mode="valid"), label=f"mean of {k}")
    for name, colour in (("scripted", "C2"), ("random", "C3")):
        if name in ret:
            m, h = rl_eval.summary(ret[name])
            a.axhline(m, ls="--", lw=1, color=colour, label=f"{name} (held out, 95 % CI)")
            a.axhspan(m - h, m + h, color=colour, alpha=0.15)
    a.legend(fontsize=7)
    a.set(xlabel=xlabel, ylabel="episode team return", title=title)
    names = list(ret)
    stats = [rl_eval.summary(ret[n]) for n in names]
    b.bar(names, [s[0] for s in stats], yerr=[s[1] for s in stats], capsize=3)
    b.set(ylabel="team return", title=f"{len(next(iter(ret.values())))} held-out seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--set", nargs="*", default=[], help="overrides, e.g. cave.length_m=120.0")
    ap.add_argument("--name", default=None, help="task name in file names (default: variant)")
    ap.add_argument("--timesteps", type=int, default=150_000, help="decisions to train on")
    ap.add_argument("--envs", type=int, default=8, help="worlds in the vector env")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-seeds", type=int, default=20, help="held-out seeds 10000, 10001, ...")
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    ap.add_argument("--save", type=Path, default=None, help="write the trained model here (.zip)")
    args = ap.parse_args()
    one_thread()
    task = args.name or args.variant
    overrides = rl_eval.parse_overrides(args.set)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model, curve = train(args.variant, args.timesteps, args.seed, args.envs, overrides)
    t_train = time.perf_counter() - t0
    if args.save:
        model.save(args.save)
    seeds = rl_eval.held_out(args.eval_seeds)
    base = args.out / f"baselines_{task}.csv"
    rows = rl_eval.read_rows(base) if base.exists() else rl_eval.baselines(args.variant, seeds,
                                                                           overrides)  # fmt: skip
    rows = [r for r in rows if r["seed"] in seeds]
    for s in seeds:
        ep = rl_eval.decision_episode(args.variant, s, chooser(model, s), overrides)
        rows.append(rl_eval.row("ppo", s, ep))
    stem = args.out / f"ppo_{task}"
    rl_eval.write_rows(Path(f"{stem}_eval.csv"), rows)
    with open(f"{stem}_curve.csv", "w") as f:
        f.write("decisions,episode_team_return\n")
        f.writelines(f"{d},{r:.4f}\n" for d, r in curve)
    plot(Path(f"{stem}.png"), curve, rows, f"SB3 PPO on {task}")
    print(f"trained {args.timesteps} decisions in {t_train:.0f} s wall; {len(curve)} episodes")
    print(rl_eval.table(rows))


if __name__ == "__main__":
    main()
