"""Env throughput on the 1 km paper tube, counted in decisions, beside mpe2 in the same run.

A decision is the action of an agent that had a choice (free, with more than one feasible
action: `needs_decision`); every other agent's action is a forced hold, whatever is sent. So
for each env this prints decisions/s, env steps/s (calls to `step`), World steps/s and
simulated mission seconds per second; for the Parallel env also agent-steps/s (agents in
each step, the figure earlier versions of this script printed), which counts forced holds too.
The anchor is mpe2's simple_spread with 36 agents, in agent-steps/s (there every agent decides
every step, so its agent-steps are decisions).

Envs: the Parallel env (event clock, exact masks; then fast masks; then a 30 s tick), the
single-world decision env (`DecisionEnv`, the AEC env's clock without PettingZoo's dicts) and
the batched decision vector env (`DecisionVecEnv`, B worlds per call). Random masked actions;
each figure is the median of `--repeats` runs of about `--seconds` of CPU time (per CPU second:
one core's rate, whatever else the machine runs) that continue one episode
after `--warmup` seconds into it (the mission's start, every robot free on the rim, is not what
an episode is made of).
`--profile` prints where a single-world decision run spends its time.

    python benchmarks/bench_env.py [--seconds 3] [--repeats 3] [--agents 36] [--batch 16]
        [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import statistics
import time
import warnings

import numpy as np
from _util import report

from caveswarm.env import parallel_env
from caveswarm.env.aec import CaveswarmAECEnv
from caveswarm.env.vector import DecisionEnv, DecisionVecEnv

ONE_WORLD_TARGET = 5_000.0  # decisions/s, one world, 36 robots (issue 19)
BATCHED_TARGET = 20_000.0  # decisions/s, the batched vector env, 36 robots (issue 19)


def _clock() -> float:
    """Seconds of this process's CPU time: on a shared machine wall-clock rates follow the
    other jobs' load (mpe2 and caveswarm measured minutes apart would not compare), while the
    process's own CPU time is what one core gives it. Everything here is single-threaded."""
    return time.process_time()


def _parallel_run(penv, seconds: float, rng, fresh: bool) -> dict[str, float]:
    """Random masked actions for every agent (one vectorised draw, the same for both envs),
    from a new episode (`fresh`) or from where the last run stopped."""
    if fresh:
        penv._bench_last = penv.reset(seed=int(rng.integers(1 << 30)))
    obs, infos = penv._bench_last
    n_act = penv.action_space(penv.agents[0]).n
    steps = agent_steps = decisions = 0
    sim_s = 0.0
    t0 = _clock()
    while _clock() - t0 < seconds:
        if not penv.agents:
            obs, infos = penv.reset(seed=int(rng.integers(1 << 30)))
        agents = penv.agents
        info0 = infos[agents[0]]
        if "action_mask" in info0:
            mask = np.stack([infos[a]["action_mask"] for a in agents])
            choice = np.argmax(rng.random(mask.shape) * mask, axis=1)
        else:
            choice = rng.integers(n_act, size=len(agents))
        if "needs_decision" in info0:
            decisions += sum(infos[a]["needs_decision"] for a in agents)
        else:  # mpe2: every agent decides every step
            decisions += len(agents)
        obs, rew, term, trunc, infos = penv.step(dict(zip(agents, choice.tolist(), strict=True)))
        steps += 1
        agent_steps += len(agents)
        if infos:
            sim_s += next(iter(infos.values())).get("dt_s", 0.0)
    wall = _clock() - t0
    penv._bench_last = obs, infos
    return {"decisions": decisions / wall, "env_steps": steps / wall,
            "world_steps": steps / wall, "agent_steps": agent_steps / wall,
            "sim_s": sim_s / wall}  # fmt: skip


def _decision_run(env, seconds: float, rng, fresh: bool) -> dict[str, float]:
    """Random masked choices through a `DecisionEnv` (B=1) or a `DecisionVecEnv`, from new
    episodes (`fresh`) or from where the last run stopped."""
    vec = isinstance(env, DecisionVecEnv)
    worlds = env.envs if vec else [env]
    if fresh and vec:
        env.seed(int(rng.integers(1 << 30)))
        env.reset()
    elif fresh:
        env.reset(seed=int(rng.integers(1 << 30)))
    d0 = sum(w.core.decisions for w in worlds)
    s0 = sum(w.core.world_steps for w in worlds)
    calls = 0
    sim_s = 0.0
    t0 = _clock()
    while _clock() - t0 < seconds:
        masks = env.action_masks().reshape(len(worlds), -1)
        choice = np.argmax(rng.random(masks.shape) * masks, axis=1)
        if vec:
            _, _, _, infos = env.step(choice)
        else:
            _, _, term, trunc, info = env.step(int(choice[0]))
            infos = [info]
            if term or trunc:
                env.reset()
        sim_s += sum(i["tau_s"] for i in infos)
        calls += 1
    wall = _clock() - t0
    decisions = sum(w.core.decisions for w in worlds) - d0
    return {"decisions": decisions / wall, "env_steps": calls / wall,
            "world_steps": (sum(w.core.world_steps for w in worlds) - s0) / wall,
            "sim_s": sim_s / wall}  # fmt: skip


def _aec_run(env, seconds: float, rng, fresh: bool) -> dict[str, float]:
    """Random masked choices through `CaveswarmAECEnv`'s agent_iter protocol."""
    if fresh:
        env.reset(seed=int(rng.integers(1 << 30)))
    core = env.core
    d0, s0 = core.decisions, core.world_steps
    calls = 0
    sim_s = 0.0
    t0 = _clock()
    while _clock() - t0 < seconds:
        obs, rew, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
            if not env.agents:
                env.reset()
            continue
        t = core.t
        env.step(int(np.argmax(rng.random(info["action_mask"].shape) * info["action_mask"])))
        sim_s += core.t - t
        calls += 1
    wall = _clock() - t0
    return {"decisions": (core.decisions - d0) / wall, "env_steps": calls / wall,
            "world_steps": (core.world_steps - s0) / wall, "sim_s": sim_s / wall}  # fmt: skip


def _median(run, env, seconds: float, repeats: int, warmup_s: float) -> dict[str, float]:
    """Medians of `repeats` runs that continue one episode after a warm-up of `warmup_s`:
    compiled kernels, caches, and the start of a mission, where every robot is free on the
    rim with a choice (descend or hold) and decisions come cheap, many to a World step."""
    rng = np.random.default_rng(0)
    run(env, warmup_s, rng, True)
    runs = [run(env, seconds, rng, False) for _ in range(repeats)]
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def mpe_env(agents: int):
    try:
        from mpe2 import simple_spread_v4 as simple_spread  # mpe2 >= 1.2
    except ImportError:
        from mpe2 import simple_spread_v3 as simple_spread  # mpe2 1.1
    return simple_spread.parallel_env(N=agents, max_cycles=10**6)


def _fmt(m: dict[str, float], mpe: float) -> str:
    parts = [f"{m['decisions']:,.0f} decisions/s ({m['decisions'] / mpe:.2f}x mpe2)",
             f"{m['env_steps']:,.0f} env steps/s", f"{m['world_steps']:,.0f} World steps/s",
             f"{m['sim_s']:,.0f} sim s/s"]  # fmt: skip
    if "agent_steps" in m:
        parts.append(f"{m['agent_steps']:,.0f} agent-steps/s")
    return ", ".join(parts)


def box_micro() -> tuple[float, float]:
    """Microseconds per call (CPU time, best of 5) of putting a (36, OBS_DIM) observation into
    its box: plain `np.clip(np.nan_to_num(...))`, and the observer's `into_box` helper."""
    from caveswarm.env.observer import into_box
    from caveswarm.env.spaces import OBS_DIM, OBS_HIGH, OBS_LOW

    o = np.random.default_rng(0).normal(0.0, 3.0, (36, OBS_DIM))
    o[0, 0] = np.nan
    plain = lambda: np.clip(np.nan_to_num(o.copy(), nan=0.0, posinf=0.0, neginf=0.0),  # noqa: E731
                            OBS_LOW, OBS_HIGH)  # fmt: skip
    helper = lambda: into_box(o.copy())  # noqa: E731
    out = []
    for fn in (plain, helper):
        best = math.inf
        for _ in range(5):
            t0 = _clock()
            for _ in range(2000):
                fn()
            best = min(best, (_clock() - t0) / 2000)
        out.append(best * 1e6)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--agents", type=int, default=36)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--warmup", type=float, default=10.0, help="s into an episode before timing")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    s, r, n = args.seconds, args.repeats, args.agents
    scenario = dict(team__n_robots=n + 2)

    mpe = _median(_parallel_run, mpe_env(36), s, r, 1.0)["agent_steps"]
    print(f"anchor: mpe2 simple_spread, 36 agents: {mpe:,.0f} agent-steps/s (= decisions/s)")
    rows = [("anchor: mpe2 simple_spread, 36 agents", f"{mpe:,.0f} agent-steps/s", "-", True)]
    cases = [
        ("Parallel env, exact masks", _parallel_run, lambda: parallel_env(
            "paper_1km", max_cycles=10**6, **scenario), None),
        ("Parallel env, fast masks", _parallel_run, lambda: parallel_env(
            "paper_1km", max_cycles=10**6, exact_masks=False, **scenario), None),
        ("Parallel env, fast masks, 30 s tick", _parallel_run, lambda: parallel_env(
            "paper_1km", max_cycles=10**6, exact_masks=False, tick_s=30.0, **scenario), None),
        ("AEC env (one world)", _aec_run, lambda: CaveswarmAECEnv(
            "paper_1km", **scenario), ONE_WORLD_TARGET),
        ("DecisionEnv (one world)", _decision_run, lambda: DecisionEnv(
            "paper_1km", **scenario), ONE_WORLD_TARGET),
        (f"DecisionVecEnv, B={args.batch}", _decision_run, lambda: DecisionVecEnv(
            "paper_1km", num_envs=args.batch, **scenario), BATCHED_TARGET),
    ]  # fmt: skip
    for label, run, make, target in cases:
        m = _median(run, make(), s, r, args.warmup)
        what = f"paper_1km, {n} agents: {label}"
        print(f"{what}: {_fmt(m, mpe)}", flush=True)
        timed = target is not None and n == 36
        rows.append((what, f"{m['decisions']:,.0f} decisions/s",
                     f">= {target:,.0f}" if timed else "-",
                     not timed or m["decisions"] >= target))  # fmt: skip
    report(rows)
    plain_us, helper_us = box_micro()
    print(f"observation into its box, (36, 20): np.clip(np.nan_to_num) {plain_us:.1f} us, "
          f"observer.into_box {helper_us:.1f} us per call")

    if args.profile:
        env = DecisionEnv("paper_1km", **scenario)
        rng = np.random.default_rng(1)
        _decision_run(env, args.warmup, rng, True)
        prof = cProfile.Profile()
        prof.enable()
        _decision_run(env, s, rng, False)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(30)


if __name__ == "__main__":
    main()
