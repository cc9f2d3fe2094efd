"""Table 4 with fuel: robots needed and map time once propellant counts.

Every cell is the `full_map` model of `caveswarm table4` (`missions.full_map.full_map_search`,
the planner's smallest-team search): the bucket brigade's coverage plan to the mission's
default goal (95 % of the mappable wall), every robot carrying a fixed propellant load it can
never refill. A cell beyond one robot's propellant reach runs no mission and says so in the
planner's words; every other cell is the smallest team found by simulation.

Cells: the paper's tube at each length and resolution, and the `mars_pavonis` and
`moon_marius` presets at their own lengths, each at every propellant load given. A load other
than Table 1's 0.5 kg keeps the robot's wet mass at 3.0 kg: the propulsion subsystem is
0.3 kg of hardware plus the load, and the science payload gives up what the load adds
(docs/paper.md, "Table 4 with fuel").

Rows are appended to the CSV as cells finish, so a run that is stopped keeps what it did, and
a second run with the same CSV skips the cells already in it (a row is reused only if every
input of the cell matches). The markdown table is written from the CSV at the end.

    nice -n 10 python experiments/table4_fuel.py --out docs/table4_fuel.csv \\
        --markdown docs/table4_fuel.md
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

# Table 1's load and the two ends of what the paper's flight times imply (FACTS.md).
TABLE1_KG = 0.5
DEFAULT_LOADS = (0.5, 1.22, 1.07)
DEFAULT_LENGTHS = "250,500,1000,2000,5000"
DEFAULT_RES = "5,10,20,30,50,80"
PRESETS = {"paper": None, "mars_pavonis": 1500.0, "moon_marius": 2000.0}
# Table 1 mass budget (kg) the heavier loads are carved from (`physics.body.MassBudget`).
PROPULSION_HARDWARE_KG = 0.3
PAYLOAD_KG = 1.0
FIELDS = ["cave", "length_m", "res_mm2_per_px", "propellant_kg", "seed", "chain_robots",
          "max_robots", "robots", "map_time_min", "delivered_fraction", "fuel_used_kg",
          "reach_m", "need_m", "reach_limit", "reason", "trials"]  # fmt: skip
KEY_FIELDS = ("cave", "length_m", "res_mm2_per_px", "propellant_kg", "seed")


def load_overrides(cave: str, propellant_kg: float) -> dict[str, object]:
    """Scenario overrides of one (cave, load): the preset, and the mass budget of the load."""
    out: dict[str, object] = {}
    if cave != "paper":
        out["cave.preset"] = cave
    if propellant_kg != TABLE1_KG:
        out.update({
            "team.propellant_kg": propellant_kg,
            "team.budget.propulsion_kg": round(PROPULSION_HARDWARE_KG + propellant_kg, 6),
            "team.budget.payload_kg": round(PAYLOAD_KG - (propellant_kg - TABLE1_KG), 6),
        })  # fmt: skip
    return out


def plan_cells(lengths, resolutions, loads, presets, seed: int = 0) -> list[tuple]:
    """(cave, length m, res, load kg, seed) of every cell: the paper's tube at every length,
    each preset at its own length. Run order: every cell of the first load, then the paper's
    tube at the other loads, then the presets at the other loads (the presets' searches,
    wide caves and teams of a hundred robots, are the longest)."""
    cells = []
    for p in loads:
        for cave in presets:
            for d in lengths if cave == "paper" else [PRESETS[cave]]:
                for r in resolutions:
                    cells.append((cave, float(d), float(r), float(p), int(seed)))
    first = float(loads[0])
    return sorted(cells, key=lambda c: (c[3] != first, c[3] != first and c[0] != "paper"))


def cell_args(cell: tuple) -> tuple:
    """`missions.table4.run_cell`'s arguments for one cell: the table4 full_map cell with the
    cell's cave and load."""
    cave, d, r, p, seed = cell
    return (d, r, seed, "paper", load_overrides(cave, p), "full_map")


def fuel_row(cell: tuple, m: dict) -> dict[str, object]:
    """The CSV row of one finished cell."""
    row = {k: m[k] for k in FIELDS if k in m}
    row.update(zip(KEY_FIELDS, cell, strict=True))
    row["trials"] = json.dumps([[n, o, round(f, 4)] for n, o, f, _ in m["trials"]])
    return row


def _search_order(cell: tuple, cells: list[tuple]) -> tuple:
    """Searches run by load in the plan's order, the paper's tube before the presets, then
    shortest cave first (fewest robots, shortest missions), coarsest resolution first."""
    cave, d, r, p, _ = cell
    loads = list(dict.fromkeys(c[3] for c in cells))
    return (loads.index(p), cave != "paper", d, -r)


def _key(row) -> tuple:
    return (str(row["cave"]), float(row["length_m"]), float(row["res_mm2_per_px"]),
            float(row["propellant_kg"]), int(row["seed"]))  # fmt: skip


def read_rows(path: Path) -> dict[tuple, dict[str, str]]:
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        return {_key(r): r for r in csv.DictReader(f)}


def _fmt_robots(row) -> str:
    robots = row["robots"]
    if robots in (None, "", "None"):
        return "none"
    return str(int(float(robots)))


def render_markdown(rows: list[dict], cells: list[tuple] | None = None) -> str:
    """The fuel table: one row per (cave, length, resolution), a robots / map-time pair per
    load; a cell no team can map says why (the planner's reason, shortened to its kind); a
    planned cell (`cells`) with no row yet is "not run"."""
    keys = [_key(r) for r in rows] + [tuple(c) for c in cells or []]
    loads = sorted({k[3] for k in keys})
    by = {_key(r): r for r in rows}
    places = sorted({k[:3] for k in keys}, key=lambda k: (k[0] != "paper", k[0], k[1], k[2]))
    seed = keys[0][4] if keys else 0
    head = (
        "| cave | length | res mm^2/px | eq. 7 robots | "
        + " | ".join(f"{p:g} kg: robots | {p:g} kg: map time (min)" for p in loads)
        + " |"
    )
    lines = [head, "|---|---:|---:|---:|" + "---:|---:|" * len(loads)]
    # eq. 7 depends on the cave alone: any row of the cave gives it
    chains = {(str(r["cave"]), float(r["length_m"])): str(r["chain_robots"]) for r in rows}
    for cave, d, r in places:
        out, chain = [], chains.get((cave, d), "")
        for p in loads:
            row = by.get((cave, d, r, p, seed))
            if row is None:
                out += ["not run", ""]
                continue
            robots = _fmt_robots(row)
            if robots == "none":
                why = "reach" if "reaches" in str(row["reason"]) else "no team up to "
                why += "" if why == "reach" else str(row["max_robots"])
                out += [f"none ({why})", "-"]
            else:
                out += [robots, f"{float(row['map_time_min']):.1f}"]
        lines.append(f"| {cave} | {d / 1000:g} km | {r:g} | {chain} | " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default=DEFAULT_LENGTHS, help="paper-tube lengths, m or km")
    ap.add_argument("--resolutions", default=DEFAULT_RES, help="mm^2 per pixel")
    ap.add_argument(
        "--loads",
        default=",".join(f"{p:g}" for p in DEFAULT_LOADS),
        help="propellant per robot, kg, comma-separated (run in this order)",
    )
    ap.add_argument(
        "--presets", default=",".join(PRESETS), help=f"caves, comma-separated: {', '.join(PRESETS)}"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None, help="processes [default: all cores]")
    ap.add_argument("--out", default="docs/table4_fuel.csv", help="CSV (appended, resumed)")
    ap.add_argument("--markdown", default=None, help="also write the markdown table here")
    ap.add_argument(
        "--render", action="store_true", help="run nothing: the tables from the CSV's rows"
    )
    return ap.parse_args(argv)


def _checked(args: argparse.Namespace):
    """The run's inputs, checked before any cell starts (ConfigError naming the option)."""
    from caveswarm.cli_mapping import parse_lengths_m, parse_resolutions
    from caveswarm.errors import ConfigError
    from caveswarm.inputs import check_seed
    from caveswarm.outputs import check_output

    lengths, res = parse_lengths_m(args.lengths), parse_resolutions(args.resolutions)
    loads = []
    for part in args.loads.split(","):
        try:
            p = float(part)
        except ValueError:
            p = math.nan
        if not 0.0 < p <= 2.0:
            raise ConfigError("--loads", args.loads, "comma-separated loads in (0, 2] kg")
        loads.append(p)
    presets = [p.strip() for p in args.presets.split(",")]
    for p in presets:
        if p not in PRESETS:
            raise ConfigError("--presets", p, f"must be one of {', '.join(PRESETS)}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    check_seed(args.seed, "--seed")
    out = check_output(args.out, "--out", suffixes=(".csv",))
    md = None if args.markdown is None else check_output(args.markdown, "--markdown",
                                                         suffixes=(".md",))  # fmt: skip
    cells = plan_cells(lengths, res, loads, presets, args.seed)
    from caveswarm.missions.table4 import cell_scenario

    for cave, d, r, p, seed in cells:  # every scenario is valid before the first cell runs
        cell_scenario(d, r, seed, "paper", load_overrides(cave, p))
    return cells, out, md


def _run(todo: list[tuple], out: Path, done: dict, workers: int | None) -> None:
    """Run the cells `todo` ((run_cell args, cell) pairs), appending a CSV row as each ends."""
    from caveswarm.missions.table4 import iter_cells, run_bound_cell, run_cell

    new = not out.exists()
    with out.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()

        def record(cell: tuple, m: dict) -> None:
            row = fuel_row(cell, m)
            w.writerow(row)
            f.flush()
            done[_key(row)] = row

        # First the planner's bounds of every cell (seconds each): the cells no team can map
        # are done then; the rest are searched, smallest cave and team first, so a run that is
        # stopped early has settled as many cells as it could.
        cell_of = {id(a): c for a, c in todo}  # iter_cells hands back the very tuple it got
        by_cave = sorted(todo, key=lambda ac: (ac[1][0], ac[1][1]))  # one cave, all its cells
        searches = []
        for a, m in iter_cells(run_bound_cell, [a for a, _ in by_cave], workers, "bounds"):
            if m is None:
                searches.append((a, cell_of[id(a)]))
            else:
                record(cell_of[id(a)], m)
        cells = [c for _, c in todo]
        searches.sort(key=lambda ac: _search_order(ac[1], cells))
        cell_of = {id(a): c for a, c in searches}
        for a, m in iter_cells(run_cell, [a for a, _ in searches], workers, "searches"):
            record(cell_of[id(a)], m)


def main(argv: list[str] | None = None) -> int:
    from caveswarm.errors import CaveswarmError

    args = _parse(argv)
    try:
        cells, out, md = _checked(args)
    except CaveswarmError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.render and not out.exists():
        print(f"error: --out = {str(out)!r}: no CSV to render (--render)", file=sys.stderr)
        return 2
    done = read_rows(out)
    todo = [] if args.render else [(cell_args(c), c) for c in cells if c not in done]
    if todo:
        _run(todo, out, done, args.workers)
    rows = [done[c] for c in cells if c in done]  # in the plan's order: any worker count
    table = render_markdown(rows, cells)
    if md is not None:
        md.write_text(table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
