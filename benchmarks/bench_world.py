"""World simulation speed (issue 6 targets). Prints medians beside targets and anchors.

    python benchmarks/bench_world.py [--quick] [--no-scale]

- the 1 km paper mission (36 robots, 5 mm^2/px, the paper's plan) end to end: target < 10 s;
- world steps with random actions, 36 robots in the 1 km cave: target >= 20k robot-steps/s
  (robot-steps: robots x world steps), against mpe2's simple_spread with 36 agents and random
  actions (agent-steps: agents x env steps), measured in the same run, as a ratio;
- scale: a 20 km cave with 700 robots mapped to full coverage: time and peak memory.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

import numpy as np
from _util import report

from caveswarm.config import Scenario
from caveswarm.missions.table4 import run_cell
from caveswarm.policies import RandomTeam
from caveswarm.sim.world import World

_SCALE = """
import json, resource, time
from caveswarm.config import Scenario
from caveswarm.missions import run_mission
s = Scenario.from_dict({"name": "scale", "cave": {"preset": "paper", "length_m": 20000.0},
    "team": {"n_robots": 700, "propellant_limit": False},
    "mission": {"resolution_mm2_per_px": 80.0, "coverage_fraction": 0.95}})
t0 = time.perf_counter()
m = run_mission(s)
m["wall_s"] = time.perf_counter() - t0
m["peak_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
print(json.dumps(m))
"""


def world_steps_per_s(seconds: float) -> tuple[float, int]:
    """Robot-steps per second of the world under the random team, after a warm-up."""
    s = Scenario.load("paper_1km").with_overrides({"team.propellant_limit": False})
    w = World(s)
    policy = RandomTeam()
    policy.reset(w)
    for _ in range(100):
        w.step(policy.act(w))
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        w.step(policy.act(w))
        n += 1
    return n * w.n / (time.perf_counter() - t0), w.n


def mpe_agent_steps_per_s(seconds: float, n_agents: int) -> float:
    from bench_env import mpe_env  # simple_spread_v4 (mpe2 1.2) or v3 (1.1)

    env = mpe_env(n_agents)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    spaces = {a: env.action_space(a) for a in env.agents}
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step({a: int(rng.integers(spaces[a].n)) for a in env.agents})
        n += 1
    return n * n_agents / (time.perf_counter() - t0)


def main(quick: bool, scale: bool) -> None:
    rows = []
    runs = [run_cell((1000.0, 5.0, 0, "paper")) for _ in range(1 if quick else 3)]
    times = []
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        run_cell((1000.0, 5.0, 0, "paper"))
        times.append(time.perf_counter() - t0)
    t = statistics.median(times)
    m = runs[0]
    rows.append((f"1 km paper mission, {m['robots']} robots, 5 mm^2/px ({m['panoramas']} "
                 f"panoramas, {m['map_time_min']:.0f} min mission)", f"{t:.2f} s", "< 10 s",
                 t < 10.0))
    secs = 3.0 if quick else 8.0
    world = statistics.median(world_steps_per_s(secs)[0] for _ in range(1 if quick else 3))
    mpe = statistics.median(mpe_agent_steps_per_s(secs, 36) for _ in range(1 if quick else 3))
    rows.append(("world, random actions, 36 robots, 1 km cave", f"{world:,.0f} robot-steps/s",
                 ">= 20,000", world >= 20_000))
    rows.append(("anchor: mpe2 simple_spread, 36 agents, random", f"{mpe:,.0f} agent-steps/s",
                 f"ratio world/mpe2 = {world / mpe:.1f}x", True))
    if scale:
        out = subprocess.run([sys.executable, "-c", _SCALE], capture_output=True, text=True,
                             check=True)
        m = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append((f"20 km cave, 700 robots, 80 mm^2/px to {m['delivered_fraction']:.0%} "
                     f"({m['outcome']}, {m['time_s'] / 3600:.1f} h mission, "
                     f"{m['panoramas']} panoramas)", f"{m['wall_s']:.0f} s, "
                     f"{m['peak_gib']:.2f} GiB peak", "report", True))
    report(rows)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv, scale="--no-scale" not in sys.argv)
