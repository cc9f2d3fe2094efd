"""Coverage and Table 4 speed (issue 5 targets). Prints medians beside targets.

python benchmarks/bench_coverage.py

- one full panorama (12 turret images + top) of one robot in the 1 km `paper` cave: < 20 ms
- 36 robots' panoramas in one `capture` call: < 0.5 s
- the analytic Table 4 for 1000 (d, r) cells, paper_fit and eq9_literal: < 1 s
Anchor measured in the same run: embree first-hit rays per second on the same mesh.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np
from _util import median_time, report

from caveswarm.cave import generate, preset
from caveswarm.mapping.coverage import CoverageMap
from caveswarm.mapping.feasibility import table4


def median_cpu_s(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    """Median process CPU time of fn(), s: less sensitive than wall time to other jobs."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main() -> None:
    cave = generate(preset("paper", length_m=1000.0), seed=7)
    cov = CoverageMap(cave)
    n_faces = len(cave.mesh.faces)

    one = cave.floor_point([500.0])
    one[:, 2] += cave.spec.robot_radius_m

    def panorama_one() -> None:
        cov.reset()  # a fresh map: every face in range costs its occlusion rays
        cov.capture(one, 0.3)

    stations = np.linspace(15.0, 985.0, 36)
    many = cave.floor_point(stations)
    many[:, 2] += cave.spec.robot_radius_m

    def panorama_36() -> None:
        cov.reset()
        cov.capture(many, np.linspace(0.0, 6.0, 36))

    d = np.linspace(100.0, 5000.0, 40)
    r = np.linspace(2.0, 100.0, 25)

    def table_1000() -> None:
        table4(d, r, models=("paper_fit", "eq9_literal"))

    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(1_000_000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origins = np.broadcast_to(one, dirs.shape)

    t1 = median_time(panorama_one, repeats=21)
    t36 = median_time(panorama_36, repeats=7)
    tt = median_time(table_1000, repeats=7)
    t_rays = median_time(lambda: cave.first_hit(origins, dirs), repeats=3)
    c1 = median_cpu_s(panorama_one, 21)
    c36 = median_cpu_s(panorama_36, 7)
    cov.reset()
    cov.capture(one, 0.3)
    seen = int(np.isfinite(cov.best_res_mm2_per_px).sum())
    print(
        f"paper cave 1 km: {n_faces} faces, ray backend {cave.ray_backend}; "
        f"one panorama marks {seen} faces; load average {os.getloadavg()[0]:.1f} on "
        f"{os.cpu_count()} cores"
    )
    report(
        [
            (
                "one robot, full panorama (13 images)",
                f"{t1 * 1e3:.1f} ms (cpu {c1 * 1e3:.1f})",
                "< 20 ms",
                t1 < 0.020,
            ),
            (
                "36 robots' panoramas, one call",
                f"{t36:.3f} s (cpu {c36:.3f})",
                "< 0.5 s",
                t36 < 0.5,
            ),
            ("Table 4, 1000 (d, r) cells, 2 models", f"{tt * 1e3:.1f} ms", "< 1 s", tt < 1.0),
            (
                "anchor: embree first-hit rays",
                f"{dirs.shape[0] / t_rays / 1e6:.2f} M rays/s",
                "-",
                True,
            ),
        ]
    )


if __name__ == "__main__":
    main()
