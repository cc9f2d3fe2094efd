"""Scoring shared by the learning experiments: every policy the same way, on the same seeds.

    python experiments/rl_eval.py --variant straight_60m_5 --out docs/img

A policy's score is the team return (sum of the team reward) of whole episodes, each run to the
mission's end: completion, or its time limit. No policy is stopped by a limit on World steps
(`NO_CYCLE_LIMIT`), and every row records the mission clock at the end (`end_s`), so a table can
show that all policies played the same horizon. The held-out seeds are 10000, 10001, ...;
training uses seeds below 10000.

Baselines (the command above writes `<out>/baselines_<variant>.csv`, which the training
scripts read instead of re-running the slow scripted team):
- scripted: the scenario's scripted team (`mission.policy`: the fuel-aware team) driven through
  the env's `step_world`;
- random: a uniform draw over each decider's feasible actions (its mask), through `DecisionEnv`;
- hold: every decider holds. No robot ever descends, so it scores 0: the floor.

`summary` gives a mean with its 95 % confidence interval (Student t over seeds) and
`paired` a paired comparison over the same seeds (mean difference, its 95 % CI, the two-sided
p of a paired t-test): the seeds fix the cave's random streams, so pairing removes the part of
the spread the seed explains.
"""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HELD_OUT_BASE = 10_000
FIELDS = ["policy", "seed", "team_return", "end_s", "delivered_pct", "decisions"]


def held_out(n: int) -> list[int]:
    return list(range(HELD_OUT_BASE, HELD_OUT_BASE + n))


def decision_episode(variant: str, seed: int, choose: Callable, overrides: dict | None = None):
    """One whole episode of a `DecisionEnv`; `choose(obs, info)` -> action. Returns the row
    fields (team return, mission clock at the end, delivered %, decisions)."""
    from caveswarm.env.vector import DecisionEnv

    env = DecisionEnv(variant, **(overrides or {}))
    obs, info = env.reset(seed=seed)
    total, done, n = 0.0, False, 0
    while not done:
        obs, r, term, trunc, info = env.step(choose(obs, info))
        total += r
        n += 1
        done = term or trunc
    w = env.core.penv.world
    return total, float(w.t), 100.0 * float(w.delivered_fraction), n


def scripted_episode(variant: str, seed: int, overrides: dict | None = None):
    """The scenario's scripted team through the env's `step_world`, to the mission's end."""
    from caveswarm.env import parallel_env
    from caveswarm.env.decisions import NO_CYCLE_LIMIT
    from caveswarm.missions import make_policy

    penv = parallel_env(variant, max_cycles=NO_CYCLE_LIMIT, **(overrides or {}))
    penv.reset(seed=seed)
    m = penv.scenario.mission
    policy = make_policy(m.policy, m.policy_params)
    policy.reset(penv.world)
    total, n = 0.0, 0
    while penv.agents:
        _, rew, *_ = penv.step_world(policy.act(penv.world))
        total += max(rew.values(), default=0.0)  # share="team": every agent's is the team's
        n += 1
    w = penv.world
    return total, float(w.t), 100.0 * float(w.delivered_fraction), n


def random_chooser(seed: int) -> Callable:
    """Uniform over the decider's feasible actions (its mask), from its own generator."""
    rng = np.random.default_rng(seed)
    return lambda obs, info: int(rng.choice(np.flatnonzero(info["action_mask"])))


def baselines(variant: str, seeds: list[int], overrides: dict | None = None) -> list[dict]:
    rows = []
    for s in seeds:
        rows.append(row("scripted", s, scripted_episode(variant, s, overrides)))
        rows.append(row("random", s, decision_episode(variant, s, random_chooser(s), overrides)))
        rows.append(row("hold", s, decision_episode(variant, s, lambda o, i: 0, overrides)))
    return rows


def row(policy: str, seed: int, fields: tuple) -> dict[str, Any]:
    ret, end_s, delivered, n = fields
    return {"policy": policy, "seed": seed, "team_return": ret, "end_s": end_s,
            "delivered_pct": delivered, "decisions": n}  # fmt: skip


def write_rows(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: (v if k == "policy" else float(v)) for k, v in r.items()}
                for r in csv.DictReader(f)]  # fmt: skip


def by_policy(rows: list[dict], key: str = "team_return") -> dict[str, np.ndarray]:
    """policy -> values ordered by seed."""
    out: dict[str, list] = {}
    for r in sorted(rows, key=lambda r: r["seed"]):
        out.setdefault(r["policy"], []).append(r[key])
    return {k: np.asarray(v, float) for k, v in out.items()}


def summary(v: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t)."""
    from scipy import stats

    if len(v) < 2:
        return float(np.mean(v)), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Mean of a - b over the same seeds, the half-width of its 95 % CI, and the two-sided p of
    a paired t-test."""
    from scipy import stats

    d = a - b
    mean, half = summary(d)
    if d.std() == 0:  # identical on every seed, or a constant shift
        return mean, 0.0, 1.0 if mean == 0 else 0.0
    p = float(stats.ttest_rel(a, b).pvalue)
    return mean, half, p


def table(rows: list[dict], reference: str = "scripted") -> str:
    """Markdown: per policy the mean team return with its 95 % CI, the spread, the mission
    clock at the end, and the paired difference to `reference`."""
    ret, end, dlv = by_policy(rows), by_policy(rows, "end_s"), by_policy(rows, "delivered_pct")
    lines = ["| policy | seeds | team return (mean ± 95 % CI) | min - max | delivered % | "
             f"mission end (s, min - max) | minus {reference} (95 % CI, paired p) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, v in ret.items():
        m, h = summary(v)
        if name == reference or reference not in ret:
            diff = "-"
        else:
            dm, dh, p = paired(v, ret[reference])
            diff = f"{dm:+.1f} ± {dh:.1f} (p = {p:.2g})"
        lines.append(f"| {name} | {len(v)} | {m:.1f} ± {h:.1f} | {v.min():.1f} - {v.max():.1f} "
                     f"| {dlv[name].mean():.1f} | {end[name].min():.0f} - {end[name].max():.0f} "
                     f"| {diff} |")  # fmt: skip
    return "\n".join(lines)


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`key=value` pairs (dotted scenario keys with "__", as `parallel_env`); values as TOML."""
    import tomllib

    out = {}
    for it in items:
        k, _, v = it.partition("=")
        out[k.replace(".", "__")] = tomllib.loads(f"x = {v}")["x"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--set", nargs="*", default=[], help="overrides, e.g. cave.length_m=120.0")
    ap.add_argument("--name", default=None, help="task name in file names (default: variant)")
    ap.add_argument("--eval-seeds", type=int, default=20)
    ap.add_argument("--out", type=Path, default=Path("runs"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = baselines(args.variant, held_out(args.eval_seeds), parse_overrides(args.set))
    write_rows(args.out / f"baselines_{args.name or args.variant}.csv", rows)
    print(table(rows))


if __name__ == "__main__":
    main()
