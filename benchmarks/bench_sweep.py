"""Sweep machinery: overhead per run on the local backend, and experiments/table4.toml end to end.

Targets (issue 8): sweep overhead under 50 ms per run on the local backend, measured with a
trivial real run (the analytic Table 4 model, `caveswarm.sweep.analytic:table4_model`, under a
millisecond), so almost all of the time per run is the sweep's own: expansion, the process
pool (start-up included), pickling, the SQLite commit per run, the progress bar. The anchor,
measured in the same run, is the same function called in a plain loop.
Then `experiments/table4.toml` on the simulation (`run_mission`) with 1 and 2 workers: wall
time and the speed-up of 2 workers over 1 (ideal: 2 on 2 cores). Rows print as they finish.

    python benchmarks/bench_sweep.py [--runs 200] [--reps 3] [--table4-cells 250x80 250x50]
                                     [--no-table4]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

from caveswarm.config import Scenario
from caveswarm.sweep.analytic import table4_model
from caveswarm.sweep.grid import Sweep, load_sweep, sweep_from_dict
from caveswarm.sweep.runner import resolve_target, run_sweep

TABLE4 = Path(__file__).resolve().parent.parent / "experiments" / "table4.toml"


def trivial_sweep(n: int) -> Sweep:
    """About n distinct runs of the analytic model (lengths x 2 resolutions x 5 seeds)."""
    lengths = [100.0 + 10.0 * i for i in range(max(1, n // 10))]
    return sweep_from_dict(
        {
            "run": "caveswarm.sweep.analytic:table4_model",
            "base": "paper_250m",
            "vary": {"cave.length_m": lengths, "mission.resolution_mm2_per_px": [5, 80]},
            "seeds": 5,
        },
        name="overhead",
    )


def overhead_ms(n: int, workers: int, reps: int, tmp: Path) -> tuple[float, int]:
    """Median wall time per run of a whole sweep (pool start-up included), ms."""
    sweep = trivial_sweep(n)
    runs = len(sweep.runs())
    times = []
    for rep in range(reps):
        t0 = time.perf_counter()
        run_sweep(sweep, tmp / f"overhead_{workers}_{rep}.db", workers=workers, progress=False)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times) / runs, runs


def loop_ms(n: int) -> float:
    """The anchor: the same run function in a plain loop, ms per run."""
    scenarios = [Scenario.from_dict(r.scenario) for r in trivial_sweep(n).runs()]
    t0 = time.perf_counter()
    for s in scenarios:
        table4_model(s)
    return 1e3 * (time.perf_counter() - t0) / len(scenarios)


def table4_sweep(cells: list[tuple[float, float]] | None) -> Sweep:
    """experiments/table4.toml, or only some of its (length, resolution) cells."""
    sweep = load_sweep(TABLE4)
    if cells is None:
        return sweep
    data = tomllib.loads(TABLE4.read_text())
    data["base"] = sweep.base
    data["vary"] = {}
    data["zip"] = {
        "cave.length_m": [d for d, _ in cells],
        "mission.resolution_mm2_per_px": [r for _, r in cells],
    }
    return sweep_from_dict(data, name="table4")


def table4_wall_s(sweep: Sweep, workers: int, tmp: Path) -> tuple[float, int, int]:
    s = run_sweep(sweep, tmp / f"table4_{workers}.db", workers=workers, progress=True)
    return s.wall_s, s.ran, s.failed


def cell(text: str) -> tuple[float, float]:
    d, _, r = text.partition("x")
    return float(d), float(r)


def row(what: str, got: str, target: str, ok: bool | None) -> None:
    met = "-" if ok is None else ("yes" if ok else "NO")
    print(f"| {what} | {got} | {target} | {met} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs in the overhead sweep")
    ap.add_argument("--reps", type=int, default=3, help="repeats of the overhead sweep")
    ap.add_argument(
        "--table4-cells",
        type=cell,
        nargs="+",
        default=None,
        metavar="LENGTHxRES",
        help="run only these cells of table4 (e.g. 250x80 250x50); default: all 24",
    )
    ap.add_argument("--no-table4", action="store_true", help="skip the table4 benchmark")
    args = ap.parse_args()
    print("| benchmark | median | target | met |")
    print("|---|---|---|---|", flush=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        anchor = loop_ms(args.runs)
        for workers in (1, 2):
            ms, runs = overhead_ms(args.runs, workers, args.reps, tmp)
            row(
                f"sweep overhead per run, local, {workers} worker(s), {runs} runs "
                f"(plain loop: {anchor:.2f} ms/run)",
                f"{ms:.1f} ms",
                "< 50 ms",
                ms < 50.0,
            )
        if args.no_table4:
            return
        try:
            resolve_target(load_sweep(TABLE4).run)
        except Exception as exc:  # the simulation may not be there yet
            print(f"table4: skipped, the run function is not importable: {exc}")
            return
        sweep = table4_sweep(args.table4_cells)
        what = "table4.toml"
        if args.table4_cells is not None:
            what += " cells " + " ".join(f"{d:g}m/{r:g}" for d, r in args.table4_cells)
        w1, n1, f1 = table4_wall_s(sweep, 1, tmp)
        row(f"{what}, {n1} runs ({f1} failed), 1 worker, wall", f"{w1:.1f} s", "-", None)
        w2, n2, f2 = table4_wall_s(sweep, 2, tmp)
        row(f"{what}, {n2} runs ({f2} failed), 2 workers, wall", f"{w2:.1f} s", "-", None)
        row(f"{what}, speed-up of 2 workers over 1", f"{w1 / w2:.2f}x", "about 2x", w1 / w2 > 1.6)


if __name__ == "__main__":
    main()
