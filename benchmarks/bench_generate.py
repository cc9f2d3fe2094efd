"""Cave generation and line-of-sight speed (issue 2 targets). Prints medians beside targets.

python benchmarks/bench_generate.py [--quick]
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from _util import median_time, report

from caveswarm.cave import generate, preset

# The paper tube dressed with every feature: branches, rubble, meander, roughness.
FULL = dict(
    n_branches=4,
    branch_length_m=100.0,
    boulders_per_100m=5.0,
    sinuosity=1.05,
    min_bend_radius_m=20.0,
    roughness_amp_m=0.08,
)

_CHILD = """
import json, resource, sys, time
from caveswarm.cave import generate, preset
t0 = time.perf_counter()
cave = generate(preset("kazumura"), 1)
cave.centerline, cave.footprint
t = time.perf_counter() - t0
print(json.dumps({"s": t, "faces": len(cave.mesh.faces),
                  "peak_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))
"""


def ready(spec, seed):
    cave = generate(spec, seed)
    _ = cave.centerline, cave.footprint  # part of a ready cave
    return cave


def main(quick: bool = False) -> None:
    rows = []
    spec1 = preset("paper", length_m=1000.0, **FULL)
    t1 = median_time(lambda: ready(spec1, 7), repeats=3 if quick else 7)
    cave = ready(spec1, 7)
    rows.append(
        (
            f"paper 1 km, branches + skylight + rubble ({len(cave.mesh.faces):,} faces)",
            f"{t1:.3f} s",
            "< 1 s",
            t1 < 1.0,
        )
    )
    spec5 = preset("paper", length_m=5000.0, **{**FULL, "n_branches": 20})
    t5 = median_time(lambda: ready(spec5, 7), repeats=1 if quick else 3)
    rows.append(("paper 5 km, 20 branches", f"{t5:.2f} s", "< 5 s", t5 < 5.0))

    rng = np.random.default_rng(0)
    pts = np.concatenate([p.points for p in cave.passages])
    n = 1_000_000
    a = pts[rng.integers(0, len(pts), n)]
    b = pts[np.clip(rng.integers(0, len(pts), n) // 50 + rng.integers(-60, 60, n), 0, len(pts) - 1)]
    t_los = median_time(lambda: cave.occluded(a, b), repeats=5)
    rate = n / t_los
    rows.append(("LOS segment checks, 1 km cave", f"{rate / 1e6:.2f} M/s", ">= 2 M/s", rate >= 2e6))

    if not quick:
        runs = [
            json.loads(
                subprocess.run(
                    [sys.executable, "-c", _CHILD], capture_output=True, text=True, check=True
                ).stdout
            )
            for _ in range(3)
        ]
        tk = float(np.median([r["s"] for r in runs]))
        mem = float(np.median([r["peak_gib"] for r in runs]))
        rows.append(
            (f"kazumura 65.5 km ({runs[0]['faces']:,} faces)", f"{tk:.1f} s", "< 60 s", tk < 60.0)
        )
        rows.append(
            ("kazumura peak memory (whole process)", f"{mem:.2f} GiB", "< 4 GiB", mem < 4.0)
        )
    report(rows)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
