"""Fuzz campaign of the boundary: N mixed bad inputs (CLI calls, scenario files, sweep files)
through the real entry point (`caveswarm.cli.main`, in this process), each in a fresh folder.

    PYTHONPATH=$PWD python scripts/fuzz_boundary.py --n 1200 --seed 0

Prints the count of each outcome (the contract: exit 2, one line on stderr; and the breaches:
tracebacks, usage blocks, other multi-line errors, other exit codes, leftover files, calls that
ran past the time limit), the wall time, and the first examples of each breach. The inputs come
from tests/fuzz_cases.py, the catalogue the suite's hypothesis test draws from.
"""

from __future__ import annotations

import argparse
import collections
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests import fuzz_cases as fc  # noqa: E402
from tests.cli_contract import call, files_under  # noqa: E402

KEEP: Path | None = None


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang


def one(kind: str, rng: random.Random, items, root: Path, limit_s: int):
    folder = Path(tempfile.mkdtemp(dir=root))
    fc.setup_folder(folder)
    if kind == "cli":
        argv = fc.cli_call(rng)
    elif kind == "scenario":
        (folder / "s.toml").write_bytes(fc.encode(fc.scenario_text(rng, items), rng))
        argv = ["simulate", "s.toml", "--quiet", "--no-animation"]
    else:
        (folder / "w.toml").write_bytes(fc.encode(fc.sweep_text(rng), rng))
        argv = ["sweep", "w.toml", "--db", "w.db", "--quiet"]
    for name in ("s.toml", "w.toml"):  # what a file input held, to show with a breach
        if (folder / name).exists():
            data = (folder / name).read_bytes()
            base = set(fc.dotted_toml([(k, fc._toml(v)) for k, v in items]).splitlines())
            try:
                changed = [ln for ln in data.decode("utf-8-sig").splitlines() if ln not in base]
            except UnicodeDecodeError:
                changed = [repr(data[:80])]
            argv = [*argv, "# " + " | ".join(changed)[:300]]
    before = files_under(folder)
    signal.alarm(limit_s)
    t0 = time.perf_counter()
    try:
        res = call(*[a for a in argv if not a.startswith("# ")], cwd=folder)
    except Hang:
        return argv, "hang", "", time.perf_counter() - t0
    finally:
        signal.alarm(0)
    dt = time.perf_counter() - t0
    lines = res.err.splitlines()
    if "Traceback" in res.err:
        outcome = "traceback"
    elif any(line.startswith("Usage:") for line in lines):
        outcome = "usage block"
    elif res.code != 2:
        outcome = f"exit {res.code}"
    elif len(lines) != 1:
        outcome = "multi-line"
    elif files_under(folder) != before:
        outcome = "leftover files"
    else:
        outcome = "ok"
    if outcome != "ok" and KEEP is not None:  # the breach's inputs, to reproduce it
        for name in ("s.toml", "w.toml"):
            if (folder / name).exists():
                (KEEP / f"{len(list(KEEP.iterdir()))}-{name}").write_bytes(
                    (folder / name).read_bytes()
                )
    return argv, outcome, res.err, dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit-s", type=int, default=120, help="time limit of one call (s)")
    ap.add_argument("--keep", type=Path, default=None, help="copy the inputs of breaches here")
    args = ap.parse_args()
    global KEEP
    KEEP = args.keep
    signal.signal(signal.SIGALRM, _alarm)
    rng = random.Random(args.seed)
    items = fc.base_scenario_items()
    kinds = ["cli"] * 5 + ["scenario"] * 3 + ["sweep"] * 2
    counts: collections.Counter[str] = collections.Counter()
    by_kind: collections.Counter[str] = collections.Counter()
    examples: dict[str, list[str]] = collections.defaultdict(list)
    slowest: list[tuple[float, list[str]]] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="caveswarm-fuzz-") as root:
        for i in range(args.n):
            kind = rng.choice(kinds)
            argv, outcome, err, dt = one(kind, rng, items, Path(root), args.limit_s)
            counts[outcome] += 1
            by_kind[kind] += 1
            slowest = sorted([*slowest, (dt, argv)], key=lambda x: -x[0])[:3]
            if outcome != "ok" and len(examples[outcome]) < 5:
                examples[outcome].append(f"{argv!r:.300}\n      {err.strip()[-400:]}")
            if (i + 1) % 200 == 0:
                print(f"  {i + 1} inputs, {time.perf_counter() - t0:.0f} s: {dict(counts)}",
                      file=sys.stderr, flush=True)  # fmt: skip
    wall = time.perf_counter() - t0
    print(
        f"inputs: {args.n} ({', '.join(f'{k} {v}' for k, v in sorted(by_kind.items()))}), "
        f"seed {args.seed}, wall {wall:.1f} s ({1000 * wall / args.n:.0f} ms per input)"
    )
    for name in ("ok", "traceback", "usage block", "multi-line", "leftover files", "hang"):
        print(f"  {name:<15} {counts.pop(name, 0)}")
    for name, n in sorted(counts.items()):
        print(f"  {name:<15} {n}")
    print("slowest: " + "; ".join(f"{dt:.2f} s {argv!r:.120}" for dt, argv in slowest))
    for name, ex in examples.items():
        print(f"\n{name}:")
        for e in ex:
            print(f"  - {e}")


if __name__ == "__main__":
    main()
