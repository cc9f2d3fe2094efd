"""The env's variants driven by a scripted team: what reaches Base 0 within one episode.

Drives `parallel_env(VARIANT)` with the policy's own World orders (`step_world`) from reset
until the episode ends (mission complete, time limit or the env's `max_cycles`), at seed 0, and
prints one row per variant and policy: delivered to Base 0, imaged, panoramas, mission time.

    python experiments/env_scripted.py mars moon --policy fuel_aware --policy bucket_brigade
"""

from __future__ import annotations

import argparse

from caveswarm.env import parallel_env
from caveswarm.missions import make_policy


def episode(variant: str, policy_name: str, seed: int = 0) -> dict:
    env = parallel_env(variant)
    env.reset(seed=seed)
    world = env.world
    policy = make_policy(policy_name)
    policy.reset(world)
    steps = 0
    while env.agents:
        env.step_world(policy.act(world))
        steps += 1
    s = world.summary()
    return {"variant": variant, "policy": policy_name, "robots": world.n, "steps": steps,
            "delivered": float(s["delivered_fraction"]), "imaged": float(s["imaged_fraction"]),
            "panoramas": int(s["panoramas"]), "t_h": float(world.t) / 3600.0}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--policy", action="append", dest="policies")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print("| variant | team | robots | env steps | delivered to Base 0 | imaged | panoramas "
          "| mission time at the end |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    for v in args.variants:
        for p in args.policies or ["fuel_aware"]:
            r = episode(v, p, args.seed)
            print(
                f"| `{v}` | `{p}` | {r['robots']} | {r['steps']} | {r['delivered']:.1%} "
                f"| {r['imaged']:.1%} | {r['panoramas']} | {r['t_h']:.1f} h |",
                flush=True,
            )


if __name__ == "__main__":
    main()
