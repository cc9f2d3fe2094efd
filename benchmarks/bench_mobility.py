"""Mobility modes: propellant per metre against today's propulsive hops, and planning speed.

For each mode (`caveswarm.physics.mobility`) on a straight stretch of the paper's 4 m x 3 m tube
(Mars) and of the Moon preset: hops of 1 to 30 m, planned on the mesh at full load; the
propellant per metre (g/m) and its ratio to the propulsive hop of the same length (the anchor,
measured in the same run). Then one robot's reach along the 1 km paper tube
(`missions.plan.propellant_reach`), and mesh-checked hops planned per second (median of 3).

    PYTHONPATH=$PWD python benchmarks/bench_mobility.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from caveswarm.cave import generate, preset
from caveswarm.config import Scenario
from caveswarm.missions.plan import propellant_reach
from caveswarm.physics.body import SphereX, gravity_mps2
from caveswarm.physics.hop_plan import rest_position
from caveswarm.physics.mobility import MOBILITY
from caveswarm.sim.world import build_cave

LENGTHS_M = (1.0, 2.0, 4.0, 8.0, 15.0, 30.0)


def per_metre(cave, g: float, robot: SphereX) -> dict[str, list[float]]:
    """Propellant per metre (g/m), median over 5 start points past the skylight, per mode and
    hop length."""
    x0 = cave.spec.skylight_radius_m + np.linspace(5.0, 20.0, 5)
    out: dict[str, list[float]] = {}
    for name, m in MOBILITY.items():
        row = []
        for d in LENGTHS_M:
            a = rest_position(cave, np.column_stack([x0, np.zeros(5)]), robot.radius_m)
            b = rest_position(cave, np.column_stack([x0 + d, np.zeros(5)]), robot.radius_m)
            p = m.plan(cave, a, b, fuel_kg=np.full(5, robot.propellant_kg), robot=robot, g=g)
            row.append(float(np.median(p.propellant_kg)) * 1000.0 / d)
        out[name] = row
    return out


def speed(cave, g: float, robot: SphereX) -> dict[str, float]:
    rng = np.random.default_rng(0)
    K = 400
    x = rng.uniform(3.0, 30.0, K)
    d = rng.uniform(1.0, 25.0, K)
    a = rest_position(cave, np.column_stack([x, np.zeros(K)]), robot.radius_m)
    b = rest_position(cave, np.column_stack([x + d, np.zeros(K)]), robot.radius_m)
    out = {}
    for name, m in MOBILITY.items():
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            m.plan(cave, a, b, fuel_kg=np.full(K, 0.5), robot=robot, g=g)
            runs.append(time.perf_counter() - t0)
        out[name] = K / statistics.median(runs)
    return out


def main() -> None:
    robot = SphereX()
    for label, name in (("Mars, paper tube", "paper"), ("Moon, moon_marius", "moon_marius")):
        spec = preset(name, n_branches=0, boulders_per_100m=0.0, sinuosity=1.0)
        cave = generate(
            preset(
                name,
                length_m=spec.skylight_radius_m + 70.0,
                n_branches=0,
                boulders_per_100m=0.0,
                sinuosity=1.0,
            ),
            0,
        )
        g = gravity_mps2(cave.spec.body)
        table = per_metre(cave, g, robot)
        print(f"\n{label}: propellant per metre (g/m) [ratio to propulsive]")
        print("| mode | " + " | ".join(f"{d:g} m" for d in LENGTHS_M) + " |")
        print("|---|" + "---|" * len(LENGTHS_M))
        for mode, row in table.items():
            cells = [
                f"{v:.3f} [{v / a:.2f}]" for v, a in zip(row, table["propulsive"], strict=True)
            ]
            print(f"| {mode} | " + " | ".join(cells) + " |")
        if name == "paper":
            hz = speed(cave, g, robot)
            print("mesh-checked hops planned per second (400 random hops, median of 3):")
            for mode, v in hz.items():
                print(f"  {mode}: {v:,.0f} hops/s ({v / hz['propulsive']:.2f}x propulsive)")
    s = Scenario.load("paper_1km")
    cave = build_cave(s)
    print("\none robot's reach along paper_1km (0.5 kg, kerosene/H2O2):")
    for mode in MOBILITY:
        reach, far, limit = propellant_reach(s, cave, mode)
        print(f"  {mode}: {reach:.0f} m of {far:.0f} m ({limit})")


if __name__ == "__main__":
    main()
