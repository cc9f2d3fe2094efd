"""RLlib PPO on the caveswarm Parallel env: one policy shared by every robot.

    python experiments/train_rllib.py --variant straight_60m_5 --iterations 3

Runs where caveswarm is installed (a wheel, not the checkout): RLlib's env runners import the
env by name, so it must be importable without the repository on PYTHONPATH. Needs the `rllib`
extra (ray[rllib] pins gymnasium, so it gets a venv of its own: docs/env.md). Prints one line
per iteration (env steps sampled, mean episode return when an episode finished) and exits 0.
"""

from __future__ import annotations

import argparse
import json


def make_env(config: dict):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from caveswarm.env import parallel_env

    variant = config.get("variant", "straight_60m_5")
    max_cycles = int(config.get("max_cycles", 200))
    return ParallelPettingZooEnv(parallel_env(variant, max_cycles=max_cycles))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--batch", type=int, default=400, help="env steps per iteration")
    args = ap.parse_args()
    import torch

    # One thread: torch's default pool makes these small networks several times slower here
    # (tiny batches: the threads mostly synchronise, and they compete with the env for cores).
    torch.set_num_threads(1)
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    register_env("caveswarm", make_env)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    config = (
        PPOConfig()
        .environment("caveswarm", env_config={"variant": args.variant, "max_cycles": 200})
        .env_runners(num_env_runners=0, rollout_fragment_length="auto")
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
        .training(train_batch_size_per_learner=args.batch, minibatch_size=100, num_epochs=2)
        .learners(num_learners=0)
    )
    algo = config.build_algo()
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        line = {"iteration": i + 1,
                "env_steps": runners.get("num_env_steps_sampled_lifetime"),
                "episode_return_mean": runners.get("episode_return_mean")}  # fmt: skip
        print(json.dumps(line), flush=True)
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
