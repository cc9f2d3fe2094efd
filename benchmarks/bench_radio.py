"""Radio hot paths in the 1 km paper cave: link graph + routes, and one transport interval.

Targets (issue 4): links + routes for 300 robots < 2 ms per update, 1000 robots < 20 ms;
transport of one interval for 300 robots < 1 ms. The anchor measured in the same run is the
same routing done by networkx (what a user would write without a compiled search).

    python benchmarks/bench_radio.py [--reps 50]
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Callable

import networkx as nx
import numpy as np

from caveswarm.cave import Cave, generate, preset
from caveswarm.radio import Transport, disk_los, routes_to_base, to_networkx


def robots(cave: Cave, n: int, rng: np.random.Generator) -> np.ndarray:
    """Base 0, Base 1, then n - 2 robots resting on the floor at random stations and offsets."""
    s = rng.uniform(0.0, cave.spec.length_m, n - 2)
    off = rng.uniform(-1.2, 1.2, n - 2)
    pts = np.vstack([cave.floor_point(si, 0, oi) for si, oi in zip(s, off, strict=True)])
    pts[:, 2] += cave.spec.robot_radius_m
    return np.vstack([cave.base0, cave.base1, pts])


def median_ms(fn: Callable[[], object], reps: int) -> float:
    fn()  # warm caches
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(t))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=50)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    cave = generate(preset("paper", length_m=1000.0), seed=0)
    print(f"cave: paper 1 km, {len(cave.mesh.faces)} faces, ray backend {cave.ray_backend}")
    print(f"{'benchmark':<44} {'median':>10} {'target':>10}  note")

    for n, target in ((300, 2.0), (1000, 20.0)):
        pos = robots(cave, n, rng)

        def update(pos: np.ndarray = pos) -> object:
            links = disk_los(pos, cave)
            return routes_to_base(links, 0)

        ms = median_ms(update, args.reps)
        links = disk_los(pos, cave)
        r = routes_to_base(links)
        ms_links = median_ms(lambda pos=pos: disk_los(pos, cave), args.reps)
        g = to_networkx(links)
        ms_nx = median_ms(lambda g=g: nx.single_source_shortest_path(g, 0), args.reps)
        ms_rt = median_ms(lambda links=links: routes_to_base(links, 0), args.reps)
        print(
            f"{f'links + routes, {n} robots':<44} {ms:>8.2f}ms {target:>8.1f}ms  "
            f"{links.n_links} links, {int(r.reachable.sum())} reach Base 0, max "
            f"{int(r.hops.max())} hops; links alone {ms_links:.2f} ms"
        )
        print(
            f"{f'  routes only: ours vs networkx, {n}':<44} {ms_rt:>8.2f}ms {'':>10}  "
            f"networkx {ms_nx:.2f} ms (anchor, {ms_nx / ms_rt:.1f}x)"
        )

    n = 300
    pos = robots(cave, n, rng)
    links = disk_los(pos, cave)
    r = routes_to_base(links)
    tr = Transport(n, 50_000_000)
    # every robot holds a few images' worth of data, plus a command for each robot
    t = 0.0
    for _ in range(5):
        tr.generate(np.arange(2, n), 200_000, t)
        tr.generate(0, 200, t, dst=np.arange(2, n))
        t += 1.0
        tr.step(links, r, t, 1.0)

    def one_interval() -> None:
        c = copy.deepcopy(tr)
        t0 = time.perf_counter()
        c.step(links, r, t, 1.0)
        one_interval.dt.append(time.perf_counter() - t0)

    one_interval.dt = []
    for _ in range(args.reps + 1):
        one_interval()
    ms = 1e3 * float(np.median(one_interval.dt[1:]))
    print(
        f"{'transport, one 1 s interval, 300 robots':<44} {ms:>8.2f}ms {1.0:>8.1f}ms  "
        f"{tr._chunks.shape[1]} chunks buffered, {int(r.hops.max())} levels, "
        f"{tr.delivered_bytes / 1e6:.1f} MB delivered so far"
    )

    # light load: one 1 kB message from the deepest robot, crossing every hop in one interval
    deepest = int(np.argmax(r.hops))
    lone = Transport(n, 50_000_000)
    lone.generate(deepest, 1000, t)
    dts = []
    for _ in range(args.reps):
        c = copy.deepcopy(lone)
        t0 = time.perf_counter()
        c.step(links, r, t, 1.0)
        dts.append(time.perf_counter() - t0)
    assert c.delivered_bytes == 1000
    print(
        f"{'  light load: 1 message, ' + str(int(r.hops[deepest])) + ' hops, 1 interval':<44} "
        f"{1e3 * float(np.median(dts)):>8.2f}ms {'':>10}  one chunk, a wave per hop (no target)"
    )


if __name__ == "__main__":
    main()
