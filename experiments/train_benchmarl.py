"""BenchMARL MAPPO on the caveswarm Parallel env, through a custom BenchMARL task.

    python experiments/train_benchmarl.py --variant straight_60m_5 --frames 1200 --out /tmp/bm

BenchMARL 1.5.2 (the newest release) requires torchrl>=0.10,<0.12, so it cannot share an
environment with the `rl` extra (torchrl 0.15): run this from a venv of its own with torch
2.13.0 (CPU), torchrl 0.11.1, tensordict 0.11 and benchmarl 1.5.2 (docs/env.md, "BenchMARL").
The task is TorchRL's `PettingZooWrapper` over `parallel_env` (masks on, one group, episodes to
the mission's time limit); BenchMARL's own MAPPO and MLP configs, shrunk to a short run.
Prints BenchMARL's mean episode reward per iteration (its csv logger) and exits 0.
"""

from __future__ import annotations

import argparse
from pathlib import Path

try:  # BenchMARL lives in a venv of its own (module doc); importable without it for the docs
    from benchmarl.environments.common import TaskClass
except ImportError:  # pragma: no cover
    TaskClass = object


class CaveswarmTask(TaskClass):
    """A caveswarm variant as a BenchMARL task; config: {"variant": name}."""

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        from torchrl.envs.libs.pettingzoo import PettingZooWrapper

        from caveswarm.env import parallel_env
        from caveswarm.env.decisions import NO_CYCLE_LIMIT

        variant = self.config["variant"]
        return lambda: PettingZooWrapper(
            parallel_env(variant, max_cycles=NO_CYCLE_LIMIT), use_mask=True,
            done_on_any=False, categorical_actions=True, seed=seed, device=device,
        )  # fmt: skip

    def supports_continuous_actions(self):
        return False

    def supports_discrete_actions(self):
        return True

    def has_render(self, env):
        return False

    def max_steps(self, env):
        return 10**6  # episodes end at the mission's time limit

    def group_map(self, env):
        return env.group_map

    def observation_spec(self, env):
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for key in list(spec[group].keys()):
                if key != "observation":
                    del spec[group][key]
        return spec

    def action_mask_spec(self, env):
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for key in list(spec[group].keys()):
                if key != "action_mask":
                    del spec[group][key]
        return spec

    def info_spec(self, env):
        return None

    def state_spec(self, env):
        return None

    def action_spec(self, env):
        return env.full_action_spec

    @staticmethod
    def env_name():
        return "caveswarm"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--frames", type=int, default=1200, help="env steps to train on")
    ap.add_argument("--batch", type=int, default=600, help="frames per iteration")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/benchmarl"))
    args = ap.parse_args()
    import torch
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    # One thread: torch's default pool makes these small networks several times slower here
    # (tiny batches: the threads mostly synchronise, and they compete with the env for cores).
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    cfg = ExperimentConfig.get_from_yaml()
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"
    cfg.max_n_frames = args.frames
    cfg.on_policy_collected_frames_per_batch = args.batch
    cfg.on_policy_n_envs_per_worker = 1
    cfg.on_policy_n_minibatch_iters = 4
    cfg.on_policy_minibatch_size = 200
    cfg.lr = 5e-4
    cfg.evaluation = False
    cfg.render = False
    cfg.loggers = ["csv"]
    cfg.create_json = False
    cfg.save_folder = str(args.out)
    cfg.checkpoint_at_end = False
    task = CaveswarmTask("caveswarm", {"variant": args.variant})
    exp = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
                     model_config=MlpConfig.get_from_yaml(),
                     critic_model_config=MlpConfig.get_from_yaml(), seed=args.seed,
                     config=cfg)  # fmt: skip
    exp.run()
    for f in sorted(Path(exp.folder_name).rglob("*episode_reward_mean*.csv")):
        print(f.relative_to(exp.folder_name), f.read_text().strip().replace("\n", " | "))
    print(f"BenchMARL MAPPO: {exp.n_iters_performed} iterations, {exp.total_frames} frames")


if __name__ == "__main__":
    main()
