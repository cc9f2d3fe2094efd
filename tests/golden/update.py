"""Store the golden figures anew, or show what moved: `python -m tests.golden.update`.

    python -m tests.golden.update                 recompute every group, print what moved, store
    python -m tests.golden.update mesh mission    only these groups (the others stay as stored)
    python -m tests.golden.update --check         print what moved, store nothing; exit 1 if any

Run it after changing results on purpose, read what it prints, and commit
tests/golden/golden.json with the change that moved them (docs/reproducibility.md).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

from tests.golden.figures import GROUPS, STORE, compare, versions


def load() -> dict:
    """The stored figures and the versions they were measured with ({} if none yet)."""
    if not STORE.is_file():
        return {"measured_with": {}, "figures": {}}
    return json.loads(STORE.read_text())


def _write(doc: dict) -> None:
    fd, tmp = tempfile.mkstemp(dir=STORE.parent, prefix=".golden-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, STORE)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tests.golden.update",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "groups",
        nargs="*",
        metavar="GROUP",
        help=f"groups to recompute (default all: {', '.join(GROUPS)})",
    )
    ap.add_argument("--check", action="store_true", help="store nothing; exit 1 if any moved")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.groups) - set(GROUPS))
    if unknown:
        ap.error(f"unknown group(s) {', '.join(unknown)}; known: {', '.join(GROUPS)}")
    doc = load()
    stored = doc["figures"]
    figures = dict(stored)
    moved = []
    for group in args.groups or list(GROUPS):
        t0 = time.process_time()
        new = GROUPS[group]()
        cpu_s = time.process_time() - t0
        moved += compare(group, stored, new)
        figures = {k: v for k, v in figures.items() if not k.startswith(f"{group}/")}
        figures.update(new)
        print(
            f"{group}: {len(new)} figures, {len(compare(group, stored, new))} moved "
            f"({cpu_s:.1f} s CPU)",
            flush=True,
        )
    for line in moved:
        print("  " + line)
    if args.check:
        return 1 if moved else 0
    _write({"measured_with": versions(), "figures": figures})
    print(f"stored {len(figures)} figures in {STORE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
