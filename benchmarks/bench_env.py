"""Env throughput: random masked macro-actions on the 1 km paper tube, in agent-steps per second,
beside mpe2's simple_spread with 36 agents measured in the same run (the anchor).

Agents are mobile robots (`team.n_robots` = agents + 2 bases). Each measurement runs steps for
about `--seconds` after a warm-up; the median of `--repeats` is printed. Modes: the default
event clock with exact masks (every hop action planned), `exact_masks=False` (only the chosen
hop planned), and a 30 s fixed tick. `--profile` prints where the time of a 36-agent run goes.

    python benchmarks/bench_env.py [--seconds 3] [--repeats 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time
import warnings

import numpy as np
from _util import report

from caveswarm.env import parallel_env

TARGET = 20_000.0  # agent-steps/s at 36 robots (issue 7)


def _run(penv, seconds: float, rng) -> float:
    """Agent-steps per second of random masked actions for about `seconds`. Actions are drawn
    for all agents in one vectorised call (uniform over the mask, or over the action space),
    the same way for both envs, so the sampler's cost is small and equal."""
    obs, infos = penv.reset(seed=int(rng.integers(1 << 30)))
    n_act = penv.action_space(penv.agents[0]).n
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if not penv.agents:
            obs, infos = penv.reset(seed=int(rng.integers(1 << 30)))
        agents = penv.agents
        if "action_mask" in infos[agents[0]]:
            mask = np.stack([infos[a]["action_mask"] for a in agents])
            choice = np.argmax(rng.random(mask.shape) * mask, axis=1)
        else:
            choice = rng.integers(n_act, size=len(agents))
        obs, rew, term, trunc, infos = penv.step(dict(zip(agents, choice.tolist(), strict=True)))
        steps += len(agents)
    return steps / (time.perf_counter() - t0)


def caveswarm_rate(agents: int, seconds: float, repeats: int, **kw) -> float:
    penv = parallel_env("paper_1km", team__n_robots=agents + 2, max_cycles=10**6, **kw)
    rng = np.random.default_rng(0)
    _run(penv, 0.5, rng)  # warm-up: caches, first hops
    return statistics.median(_run(penv, seconds, rng) for _ in range(repeats))


def mpe_rate(agents: int, seconds: float, repeats: int) -> float:
    from mpe2 import simple_spread_v3

    penv = simple_spread_v3.parallel_env(N=agents, max_cycles=10**6)
    rng = np.random.default_rng(0)
    return statistics.median(_run(penv, seconds, rng) for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    s, r = args.seconds, args.repeats

    mpe = mpe_rate(36, s, r)
    print(f"mpe2 simple_spread, 36 agents: {mpe:,.0f} agent-steps/s (anchor)")
    rows = []
    for agents in (3, 11, 36, 100):
        for label, kw in (
            ("exact masks", {}),
            ("fast masks", {"exact_masks": False}),
            ("fast masks, 30 s tick", {"exact_masks": False, "tick_s": 30.0}),
        ):
            rate = caveswarm_rate(agents, s, r, **kw)
            timed = agents == 36 and not kw  # the target: the default env
            target = f">= {TARGET:,.0f}" if timed else "-"
            rows.append(
                (
                    f"paper_1km, {agents} agents, {label}",
                    f"{rate:,.0f} /s ({rate / mpe:.2f}x mpe2)",
                    target,
                    not timed or rate >= TARGET,
                )
            )
            print(f"{rows[-1][0]}: {rows[-1][1]}", flush=True)
    report(rows)

    if args.profile:
        penv = parallel_env("paper_1km", team__n_robots=38, max_cycles=10**6)
        rng = np.random.default_rng(1)
        prof = cProfile.Profile()
        prof.enable()
        _run(penv, s, rng)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumtime").print_stats(25)


if __name__ == "__main__":
    main()
