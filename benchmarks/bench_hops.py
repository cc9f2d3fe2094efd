"""Hop planning speed: analytic (no mesh) and mesh-checked in the 1 km `paper` cave.

Prints medians beside their targets (issue 3): analytic >= 200k hops/s vectorised;
mesh-checked >= 5k hops/s. Also prints, measured in the same run, the cave queries the mesh
planner is built on (embree occlusion, clearance), since they bound its speed.

    python benchmarks/bench_hops.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from caveswarm.physics.ballistics import ballistic_min_dv
from caveswarm.physics.hop_plan import HopConfig, plan_hops_analytic
from caveswarm.physics.hop_planner import plan_hops


def _median_rate(fn, n_items: int, repeats: int) -> float:
    fn()  # warm-up: caches, BVH, KD-trees
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n_items / float(np.median(times))


def _random_floor_hops(cave, K: int, rng: np.random.Generator, max_hop_m: float = 30.0):
    L = cave.spec.length_m
    s0 = rng.uniform(5.0, L - 5.0, K)
    s1 = np.clip(s0 + rng.uniform(-max_hop_m, max_hop_m, K), 5.0, L - 5.0)
    a = cave.floor_point(s0, 0, rng.uniform(-1.0, 1.0, K))
    b = cave.floor_point(s1, 0, rng.uniform(-1.0, 1.0, K))
    a[:, 2] += 0.15
    b[:, 2] += 0.15
    return a, b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--k-analytic", type=int, default=200_000)
    ap.add_argument("--k-mesh", type=int, default=5_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    g = 3.711

    K = args.k_analytic
    R = rng.uniform(0.5, 30.0, K)
    dz = rng.uniform(-1.0, 1.0, K)
    rate_core = _median_rate(lambda: ballistic_min_dv(R, dz, 2.6, g), K, args.repeats)
    start = np.column_stack([rng.uniform(0, 1000, K), rng.uniform(-1, 1, K), np.full(K, 0.15)])
    target = start + np.column_stack([R, rng.uniform(-1, 1, K), dz])
    rate_an = _median_rate(
        lambda: plan_hops_analytic(start, target, g, ceiling_z=3.0), K, args.repeats
    )

    from caveswarm.cave import generate, preset

    t0 = time.perf_counter()
    cave = generate(preset("paper", length_m=1000.0), seed=7)
    t_gen = time.perf_counter() - t0
    Km = args.k_mesh
    a, b = _random_floor_hops(cave, Km, rng)
    plan = plan_hops(cave, a, b)
    rate_mesh = _median_rate(lambda: plan_hops(cave, a, b), Km, args.repeats)
    n_ok = int(plan.feasible.sum())
    rays_only = HopConfig(n_clearance=0)
    rate_rays = _median_rate(lambda: plan_hops(cave, a, b, config=rays_only), Km, args.repeats)

    # Anchors measured now: the queries the mesh planner spends its time in.
    pts = np.column_stack([rng.uniform(5, 990, 50_000), rng.uniform(-1, 1, 50_000),
                           rng.uniform(0.3, 2.5, 50_000)])  # fmt: skip
    rate_occ = _median_rate(lambda: cave.occluded(pts, pts + [0.5, 0.1, 0.1]), 50_000, 3)
    rate_clear = _median_rate(lambda: cave.clearance(pts[:10_000]), 10_000, 3)

    print(f"cave: paper 1 km, {len(cave.mesh.faces)} faces, backend {cave.ray_backend}, "
          f"generated in {t_gen:.2f} s")  # fmt: skip
    print(f"{'measure':<44} {'median':>14} {'target':>14}")
    print(f"{'ballistic_min_dv (closed form), hops/s':<44} {rate_core:>14,.0f} {'-':>14}")
    print(f"{'analytic planning (plan_hops_analytic), hops/s':<44} {rate_an:>14,.0f} "
          f"{'>= 200,000':>14}  {'OK' if rate_an >= 200_000 else 'MISSED'}")  # fmt: skip
    print(f"{'mesh-checked planning (plan_hops), hops/s':<44} {rate_mesh:>14,.0f} "
          f"{'>= 5,000':>14}  {'OK' if rate_mesh >= 5_000 else 'MISSED'}")  # fmt: skip
    print(f"  ({n_ok}/{Km} random floor hops up to 30 m feasible)")
    print(f"{'  same, rays only (n_clearance=0), hops/s':<44} {rate_rays:>14,.0f} "
          f"{'>= 5,000':>14}  {'OK' if rate_rays >= 5_000 else 'MISSED'}")  # fmt: skip
    print(f"{'anchor: cave.occluded, segments/s':<44} {rate_occ:>14,.0f} {'(DESIGN 4M)':>14}")
    print(f"{'anchor: cave.clearance, points/s':<44} {rate_clear:>14,.0f} {'-':>14}")


if __name__ == "__main__":
    main()
