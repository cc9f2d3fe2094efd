"""Train Stable-Baselines3 PPO on caveswarm's decisions, evaluate it against random and scripted
teams over the same mission horizon, and write the table and learning curve.

    python experiments/train_ppo.py --variant straight_60m_5 --timesteps 30000 --out docs/img

One command does it all (re-run it after the scripted team changes): training, evaluation on
20 held-out seeds, `<out>/ppo_<variant>_curve.csv` (decisions, episode team return),
`<out>/ppo_<variant>_eval.csv` (policy, seed, team return), `<out>/ppo_<variant>.png` and a
markdown table on stdout for docs/env.md.

Training goes through the decision vector env (`DecisionVecEnv`): one policy shared by every
robot (parameter sharing), one sample per decision (a robot with a choice), B worlds per call.
The transition of slot k runs from one decision in world k to the next, its reward the team
reward accrued in between (docs/env.md, "Decision-level envs").

Every policy is scored the same way: the team return (sum of the team reward) of whole
episodes, each run to the mission's time limit (or completion), on the same held-out seeds:
- ppo: the trained policy, sampled (its stochastic policy is what was trained);
- random: a uniform draw over each decider's feasible actions (its mask);
- scripted: the scenario's scripted team (`mission.policy`, bucket_brigade) through
  `step_world`, with no limit on World steps either.
Needs the `rl` extra (torch CPU, stable-baselines3).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np


def _one_thread() -> None:
    # Torch's default thread pool (one thread per core) makes these small MLPs 3-6x slower on
    # this kind of machine: the batches are tiny, so the threads spend their time in
    # synchronisation, and they fight the env (which runs in the same process) for the cores.
    import torch

    torch.set_num_threads(1)


def train(variant: str, timesteps: int, seed: int, n_envs: int):
    """A PPO model trained for `timesteps` decisions, and its (decisions, return) curve."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    from caveswarm.env.vector import DecisionVecEnv

    curve: list[tuple[int, float]] = []

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    curve.append((self.num_timesteps, float(info["episode"]["r"])))
            return True

    vec = VecMonitor(DecisionVecEnv(variant, num_envs=n_envs, seed=seed))
    model = PPO("MlpPolicy", vec, n_steps=256, batch_size=256, n_epochs=8, learning_rate=5e-4,
                gamma=0.99, gae_lambda=0.95, ent_coef=0.01, seed=seed, verbose=0,
                device="cpu")  # fmt: skip
    # SB3's default logger makes an empty folder in the temp dir on every learn().
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=timesteps, callback=Curve())
    vec.close()
    return model, curve


def decision_return(variant: str, seed: int, choose) -> float:
    """Team return of one whole episode of a `DecisionEnv`; `choose(obs, info)` -> action."""
    from caveswarm.env.vector import DecisionEnv

    env = DecisionEnv(variant)
    obs, info = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(choose(obs, info))
        total += r
        done = term or trunc
    return total


def scripted_return(variant: str, seed: int) -> float:
    """Team return of the scenario's scripted team through the env, to the same horizon."""
    from caveswarm.env import parallel_env
    from caveswarm.env.decisions import NO_CYCLE_LIMIT
    from caveswarm.missions import make_policy

    penv = parallel_env(variant, max_cycles=NO_CYCLE_LIMIT)
    penv.reset(seed=seed)
    m = penv.scenario.mission
    policy = make_policy(m.policy, m.policy_params)
    policy.reset(penv.world)
    total = 0.0
    while penv.agents:
        _, rew, *_ = penv.step_world(policy.act(penv.world))
        total += max(rew.values(), default=0.0)  # share="team": every agent's is the team's
    return total


def evaluate(variant: str, model, seeds: list[int]) -> dict[str, list[float]]:
    def ppo(obs, info):
        return int(model.predict(obs, deterministic=False)[0])

    out: dict[str, list[float]] = {"ppo": [], "random": [], "scripted": []}
    for s in seeds:
        out["ppo"].append(decision_return(variant, s, ppo))
        out["random"].append(decision_return(variant, s, random_chooser(s)))
        out["scripted"].append(scripted_return(variant, s))
    return out


def random_chooser(seed: int):
    """Uniform over the decider's feasible actions (its mask), from its own generator."""
    rng = np.random.default_rng(seed)
    return lambda obs, info: int(rng.choice(np.flatnonzero(info["action_mask"])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--timesteps", type=int, default=30_000, help="decisions to train on")
    ap.add_argument("--envs", type=int, default=8, help="worlds in the vector env")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-seeds", type=int, default=20, help="held-out seeds 10000, 10001, ...")
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    args = ap.parse_args()
    _one_thread()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / f"ppo_{args.variant}"
    t0 = time.perf_counter()
    model, curve = train(args.variant, args.timesteps, args.seed, args.envs)
    t_train = time.perf_counter() - t0
    seeds = list(range(10_000, 10_000 + args.eval_seeds))  # training uses seeds < 10000
    results = evaluate(args.variant, model, seeds)
    with open(f"{stem}_curve.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["decisions", "episode_team_return"])
        w.writerows(curve)
    with open(f"{stem}_eval.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "seed", "team_return"])
        for name, vals in results.items():
            w.writerows((name, s, f"{v:.4f}") for s, v in zip(seeds, vals, strict=True))

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    if curve:
        x, y = np.array(curve).T
        a.plot(x, y, ".", alpha=0.3, label="episodes")
        k = max(1, len(y) // 20)
        a.plot(x[k - 1 :], np.convolve(y, np.ones(k) / k, mode="valid"), label=f"mean of {k}")
        for name in ("random", "scripted"):
            a.axhline(np.mean(results[name]), ls="--", lw=1, label=f"{name} (held out)")
        a.legend(fontsize=7)
    a.set(xlabel="decisions", ylabel="episode team return", title=f"PPO on {args.variant}")
    names = list(results)
    b.bar(names, [np.mean(results[n]) for n in names], yerr=[np.std(results[n]) for n in names])
    b.set(ylabel="team return", title=f"{len(seeds)} held-out seeds, whole missions")
    fig.tight_layout()
    fig.savefig(f"{stem}.png", dpi=100)

    print(f"trained {args.timesteps} decisions in {t_train:.0f} s; {len(curve)} episodes")
    print("| policy | mean team return | std | min | max |")
    print("|---|---|---|---|---|")
    for n in names:
        v = np.array(results[n])
        print(f"| {n} | {v.mean():.1f} | {v.std():.1f} | {v.min():.1f} | {v.max():.1f} |")


if __name__ == "__main__":
    main()
