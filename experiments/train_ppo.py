"""Train Stable-Baselines3 PPO on a caveswarm env through SuperSuit, evaluate, plot.

    python experiments/train_ppo.py --variant straight_60m_5 --timesteps 30000 --out runs/ppo

One policy is shared by all robots (parameter sharing): SuperSuit's `black_death_v3` keeps
failed robots in the batch with zero observations, `pettingzoo_env_to_vec_env_v1` makes each
robot one sub-environment and `concat_vec_envs_v1` stacks copies of the env. The trained
policy is saved, then evaluated on held-out seeds against the scripted `bucket_brigade` (run
through the env with `step_world`) and against uniformly random macro-actions; the learning
curve (episode team return against timesteps) and the evaluation bars are written as PNG
(matplotlib Agg). Needs the `rl` extra (torch CPU, stable-baselines3, supersuit).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def make_vec_env(variant: str, n_copies: int = 2, **env_kwargs):
    import supersuit as ss

    from caveswarm.env import parallel_env

    penv = ss.black_death_v3(parallel_env(variant, exact_masks=False, **env_kwargs))
    vec = ss.pettingzoo_env_to_vec_env_v1(penv)
    return ss.concat_vec_envs_v1(vec, n_copies, num_cpus=0, base_class="stable_baselines3")


def train(variant: str, timesteps: int, seed: int = 0, **env_kwargs):
    """A PPO model trained for `timesteps` agent-steps, and its (timestep, return) curve."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    curve: list[tuple[int, float]] = []

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    curve.append((self.num_timesteps, float(info["episode"]["r"])))
            return True

    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecMonitor

    # SuperSuit's ConcatVecEnv has no `seed()`, which PPO(seed=...) calls: seed torch/numpy
    # here; the envs start from the variant's scenario seed and reseed themselves.
    set_random_seed(seed)
    vec = VecMonitor(make_vec_env(variant, **env_kwargs))
    model = PPO(
        "MlpPolicy",
        vec,
        n_steps=128,
        batch_size=192,
        n_epochs=6,
        learning_rate=1e-3,
        gamma=0.98,
        ent_coef=0.01,
        verbose=0,
        device="cpu",
    )
    # SB3's default logger makes an empty folder in the temp dir on every learn(); the
    # learning curve is all we keep.
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=timesteps, callback=Curve())
    vec.close()
    return model, curve


def team_return(variant: str, act, seed: int, **env_kwargs) -> float:
    """Team return (sum of one agent's shares with share='team') of one episode, where
    `act(obs, infos, env)` gives the action dict."""
    from caveswarm.env import parallel_env

    penv = parallel_env(variant, **env_kwargs)
    obs, infos = penv.reset(seed=seed)
    total = 0.0
    while penv.agents:
        obs, rew, term, trunc, infos = penv.step(act(obs, infos, penv))
        total += max(rew.values(), default=0.0)
    return total


def model_actor(model, deterministic: bool = False):
    """Actions from the trained policy; sampled by default (with a short training the argmax
    often settles on `hold` on the rim, while the sampled policy is what was trained)."""

    def act(obs, infos, penv):
        return {a: int(model.predict(o, deterministic=deterministic)[0]) for a, o in obs.items()}

    return act


def random_actor(seed: int):
    rng = np.random.default_rng(seed)

    def act(obs, infos, penv):
        return {a: int(rng.integers(penv.action_space(a).n)) for a in obs}

    return act


def scripted_return(variant: str, policy_name: str, seed: int, **env_kwargs) -> float:
    from caveswarm.env import parallel_env
    from caveswarm.missions import make_policy

    penv = parallel_env(variant, **env_kwargs)
    penv.reset(seed=seed)
    policy = make_policy(policy_name)
    policy.reset(penv.world)
    total = 0.0
    while penv.agents:
        _, rew, *_ = penv.step_world(policy.act(penv.world))
        total += max(rew.values(), default=0.0)
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--timesteps", type=int, default=30_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-seeds", type=int, nargs="+", default=[1000, 1001, 1002])
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    ap.add_argument("--deterministic", action="store_true", help="evaluate the argmax policy")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    model, curve = train(args.variant, args.timesteps, args.seed)
    model.save(args.out / "ppo_caveswarm")
    results = {
        "ppo": [
            team_return(args.variant, model_actor(model, args.deterministic), s)
            for s in args.eval_seeds
        ],
        "random": [team_return(args.variant, random_actor(s), s) for s in args.eval_seeds],
        "bucket_brigade": [
            scripted_return(args.variant, "bucket_brigade", s) for s in args.eval_seeds
        ],
    }
    (args.out / "eval.json").write_text(json.dumps(results, indent=2))
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    if curve:
        x, y = np.array(curve).T
        a.plot(x, y, ".", alpha=0.3)
        k = max(1, len(y) // 20)
        a.plot(x[k - 1 :], np.convolve(y, np.ones(k) / k, mode="valid"))
    a.set(xlabel="agent timesteps", ylabel="episode return (one agent)", title="learning curve")
    names = list(results)
    b.bar(names, [np.mean(results[n]) for n in names], yerr=[np.std(results[n]) for n in names])
    b.set(ylabel="team return", title=f"held-out seeds {args.eval_seeds}")
    fig.tight_layout()
    fig.savefig(args.out / "learning_curves.png", dpi=100)
    for n in names:
        print(f"{n:15s} mean team return {np.mean(results[n]):8.2f}  {results[n]}")


if __name__ == "__main__":
    main()
