"""Table 4 by simulation: the bucket-brigade team runs every (cave length, resolution) cell.

Each cell is a real mission in the paper's straight 4 m x 3 m tube with its skylight: the team
of eq. 7 (the relay chain the cave needs), the paper's imaging plan (a panorama every 2R on the
centreline), and the map time is the moment the last image of the plan reaches Base 0. The
paper's Table 4 ignores propellant, so the cells run with propellant counted but not limiting,
and report how much the mission would have needed beyond the Table 1 budget.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.mapping.feasibility import SIMULATED_MODELS

# Fields each cell sets itself, and the option that sets them: an override of one would be
# silently replaced in every cell, so it is refused.
CELL_FIELDS = {"cave.length_m": "--lengths", "mission.resolution_mm2_per_px": "--resolutions",
               "seed": "--seed", "mission.policy_params": "--stops"}
# The cell scenario: everything but the length and the resolution.
CELL_BASE = {
    "name": "table4_cell",
    "cave": {"preset": "paper"},
    "team": {"n_robots": "auto", "propellant_limit": False},
    "radio": {"model": "disk_los", "range_m": 30.0},
    "camera": {"criterion": "range"},
    "mission": {
        "policy": "bucket_brigade",
        "policy_params": {"stops": "paper"},
        "coverage_fraction": 1.0,
    },
}


def cell_scenario(
    length_m: float,
    res_mm2_per_px: float,
    seed: int = 0,
    stops: str = "paper",
    overrides: dict | None = None,
) -> Scenario:
    """The scenario of one cell; `overrides` (dotted scenario fields) change the cave, the
    team or the faults for the same table beyond the paper (another preset, losses, ...)."""
    for key in overrides or {}:
        for cell_key, option in CELL_FIELDS.items():
            if key == cell_key or key.startswith(cell_key + "."):
                raise ConfigError("--set", key, f"is set by each cell of the table; use {option}")
    return Scenario.from_dict(CELL_BASE).with_overrides(
        {
            **(overrides or {}),
            "cave.length_m": float(length_m),
            "mission.resolution_mm2_per_px": float(res_mm2_per_px),
            "seed": int(seed),
            "mission.policy_params": {"stops": stops},
        }
    )


def run_cell(args: tuple) -> dict[str, object]:
    """One cell's mission (a top-level function, so worker processes can run it).

    args: (length_m, res, seed, stops[, overrides[, model]]), model one of SIMULATED_MODELS
    ("simulated" when left out). The cell's cave comes from `cell_cave`, built once per
    process for all the cells of one length."""
    from caveswarm.missions import run_mission

    length_m, res, seed, stops, *rest = args
    overrides = rest[0] if rest else None
    model = rest[1] if len(rest) > 1 else "simulated"
    sc = cell_scenario(length_m, res, seed, stops, overrides)
    cave = cell_cave(sc)
    if model == "full_map":
        m = _full_map_cell(sc, cave)
    else:
        if model == "simulated_paper_ops":
            sc = sc.with_overrides({"mission.operations": "paper"})
        m = run_mission(sc, explorer_metrics=True, cave=cave)
    m["model"] = model
    m["length_m"], m["res_mm2_per_px"] = float(length_m), float(res)
    m["map_time_min"] = m["map_time_s"] / 60.0
    return m


_CAVES: dict[str, object] = {}


def cell_cave(sc: Scenario):
    """The cell's cave, generated once per process and kept for the next cell of the same
    length. Keyed on everything the cave depends on (the scenario's cave section and seed),
    so a cell never gets another's cave; only the latest cave is kept (cells run longest
    first, so a worker's cells of one length come together)."""
    import json

    from caveswarm.sim.world import build_cave

    key = json.dumps([sc.cave.model_dump(mode="json"), sc.seed], sort_keys=True)
    if key not in _CAVES:
        _CAVES.clear()
        _CAVES[key] = build_cave(sc)
    return _CAVES[key]


def run_bound_cell(args: tuple) -> dict[str, object] | None:
    """A full_map cell if the planner's closed-form bounds rule every team out (it is then done,
    and no mission runs), else None (the cell needs the search: `run_cell`). Same args as
    `run_cell`. Lets a long table settle its hopeless cells first."""
    from caveswarm.config import MissionSection
    from caveswarm.missions.full_map import full_map_scenario
    from caveswarm.missions.plan import feasibility

    length_m, res, seed, stops, overrides, _ = args
    sc = cell_scenario(length_m, res, seed, stops, overrides)
    goal = MissionSection().coverage_fraction
    sc = sc.with_overrides({"mission.coverage_fraction": goal})
    if feasibility(full_map_scenario(sc), cell_cave(sc)).within_reach:
        return None
    return run_cell(args)


def _full_map_cell(sc: Scenario, cave) -> dict[str, object]:
    """The full-map cell: the smallest team that maps the mission's default coverage goal
    within Table 1's propellant (`missions.full_map`); NaN map time if no team does."""
    from caveswarm.config import MissionSection
    from caveswarm.missions.full_map import full_map_search

    goal = MissionSection().coverage_fraction
    return full_map_search(sc.with_overrides({"mission.coverage_fraction": goal}), cave=cave)


def simulate_models(
    models,
    lengths_m,
    resolutions,
    seed: int = 0,
    stops: str = "paper",
    workers: int | None = None,
    progress: bool = True,
    overrides: dict | None = None,
) -> dict[str, dict[tuple[float, float], dict[str, object]]]:
    """Run every (length, resolution) cell of each simulated model (SIMULATED_MODELS) in one
    pool of worker processes, with a progress bar: {model: {(length_m, res): metrics}}.

    The results do not depend on the number of workers: each cell is its own seeded mission.
    """
    for name in models:
        if name not in SIMULATED_MODELS:
            raise ConfigError(
                "--model", name, f"simulated models are {', '.join(SIMULATED_MODELS)}"
            )
    for d in lengths_m:  # every cell is checked before the first starts
        for r in resolutions:
            cell_scenario(d, r, seed, stops, overrides)
    cells = [
        (float(d), float(r), seed, stops, overrides, name)
        for name in models
        for d in lengths_m
        for r in resolutions
    ]
    # Full maps first (a search runs several missions; a cell beyond one robot's reach runs
    # none and is done in seconds), then the longest cells: the pool's tail is short cells.
    # Only the order the cells start in: no result depends on it.
    cells.sort(key=lambda c: (c[5] != "full_map", -c[0] / np.sqrt(c[1])))
    out: dict[str, dict[tuple[float, float], dict[str, object]]] = {n: {} for n in models}
    for _, m in iter_cells(run_cell, cells, workers, "simulating Table 4" if progress else None):
        out[m["model"]][(m["length_m"], m["res_mm2_per_px"])] = m
    return out


def iter_cells(fn, cells: list, workers: int | None = None, desc: str | None = None):
    """``(cell, fn(cell))`` of every cell, in completion order, from a pool of `workers` processes
    (default: every core; 1: in this process), started in the order given; with a progress
    bar titled `desc` (None: no bar). Each cell is its own seeded mission, so what comes back
    does not depend on the number of workers, only the order it comes in."""
    from concurrent.futures import as_completed

    workers = min(workers or os.cpu_count() or 1, max(len(cells), 1))
    bar = None
    if desc is not None:
        from tqdm import tqdm

        bar = tqdm(total=len(cells), desc=desc, unit="cell", leave=False, dynamic_ncols=True)
    try:
        if workers == 1:
            for c in cells:
                yield c, fn(c)
                if bar is not None:
                    bar.update()
            return
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(fn, c): c for c in cells}
            try:
                for fut in as_completed(futures):
                    yield futures[fut], fut.result()
                    if bar is not None:
                        bar.update()
            except BaseException:
                for fut in futures:  # Ctrl-C or a failed cell: do not start the rest
                    fut.cancel()
                raise
    finally:
        if bar is not None:
            bar.close()


def simulate_cells(
    lengths_m,
    resolutions,
    seed: int = 0,
    stops: str = "paper",
    workers: int | None = None,
    progress: bool = True,
    overrides: dict | None = None,
    model: str = "simulated",
) -> dict[tuple[float, float], dict[str, object]]:
    """`simulate_models` for one model."""
    return simulate_models(
        [model], lengths_m, resolutions, seed, stops, workers, progress, overrides
    )[model]


_SIM_DESCRIPTIONS = {
    "simulated": (
        "sim",
        "world simulation: bucket-brigade team, relays deployed in parallel while the "
        "explorer images every 2R, map time when the last image reaches Base 0",
        (
            "robots: eq. 7 (relay chain plan); relays deploy in parallel",
            "one explorer images on the centreline every 2R (eq. 8's stops)",
            "propellant counted but not limiting (Table 4 ignores it)",
        ),
    ),
    "simulated_paper_ops": (
        "ops",
        "world simulation of the paper's operations: the chain laid one relay at a time "
        "(a 30 m hop, then a 60 s turret-turn survey), then the explorer images every 2R",
        (
            "robots: eq. 7 (relay chain plan); the unplaced relays move as one convoy",
            "each placement: the relay's hop (or travel) to its slot, correction hops, then one "
            "60 s turret turn surveying its landing site before the next relay is sent",
            "the explorer waits at the foot until the chain is laid, then images every 2R",
            "propellant counted but not limiting (Table 4 ignores it)",
        ),
    ),
    "full_map": (
        "full",
        "the smallest team that maps the mission's coverage goal (95 % of the mappable "
        "wall, every face a camera can reach) within Table 1's 0.5 kg of propellant per robot",
        (
            "bucket brigade, coverage stops (every mappable face), propellant limiting",
            "team sizes searched by simulation from eq. 7 up (missions.full_map); n/a: none can",
            "one robot's propellant reach bounds every team: robots cannot refuel",
        ),
    ),
}


def simulated_model(results: dict[tuple[float, float], dict[str, object]], name: str = "simulated"):
    """A Table 4 map-time model (`mapping.feasibility.MapTimeModel`) backed by finished runs
    of the simulated model `name` (NaN where no team reached the goal)."""
    from caveswarm.mapping.feasibility import MapTimeModel

    def fn(length_m, res, setup):
        d, r = np.broadcast_arrays(length_m, res)
        return np.vectorize(lambda a, b: results[(float(a), float(b))]["map_time_min"])(d, r)

    label, description, extra = _SIM_DESCRIPTIONS[name]
    return MapTimeModel(
        name=name,
        label=label,
        description=description,
        assumptions=(
            "the paper's cave: straight 4 m x 3 m tube on Mars with a 10 m skylight",
            *extra,
            "1 Mbit/s links, store-and-forward to Base 0",
        ),
        fn=fn,
    )


def render_breakdowns(runs: dict[str, dict[tuple[float, float], dict[str, object]]]) -> str:
    """Each simulated model's breakdown, titled, in SIMULATED_MODELS order."""
    render = {
        "simulated": render_breakdown,
        "simulated_paper_ops": render_paper_ops_breakdown,
        "full_map": render_full_map_breakdown,
    }
    return "\n".join(
        f"\n{name}: where the time goes\n\n{render[name](runs[name])}"
        for name in SIMULATED_MODELS
        if name in runs
    )


def render_paper_ops_breakdown(results: dict[tuple[float, float], dict[str, object]]) -> str:
    """The paper's operations cell by cell (minutes): the laying of the chain (relay moves and
    dwells), then the explorer's imaging, hops, waits and the data tail."""
    head = (
        "| length m | res mm^2/px | robots | map time | relays placed | laying | relay moves "
        "| dwells | panoramas (explorer) | imaging | explorer hops | other | data tail "
        "| wall mapped |"
    )
    rows = [head, "|" + "---:|" * 14]
    for (d, r), m in sorted(results.items()):
        imaging = m["explorer_imaging_s"] / 60.0
        tail = max(m["last_delivery_s"] - m["last_image_s"], 0.0) / 60.0
        hops = m["explorer_hop_s"] / 60.0
        laying = m["laying_s"] / 60.0
        other = m["map_time_min"] - laying - imaging - hops - tail
        cut = f" (cut short: {m['laying_cut_short']})" if m["laying_cut_short"] else ""
        rows.append(
            f"| {d:g} | {r:g} | {m['robots']} | {m['map_time_min']:.1f} | "
            f"{m['relays_placed']}{cut} | {laying:.1f} | {m['laying_move_s'] / 60:.1f} | "
            f"{m['laying_dwell_s'] / 60:.1f} | {round(m['explorer_imaging_s'] / 60)} | "
            f"{imaging:.1f} | {hops:.1f} | {other:.1f} | {tail:.1f} | "
            f"{100 * m['delivered_fraction']:.0f} % |"
        )
    note = (
        "\nmap time = laying (relay moves + dwells) + imaging + explorer hops + other "
        "(descent, the explorer's waits) + data tail. A dwell is one 60 s turret turn of the "
        "placed relay's landing site.\n"
    )
    return "\n".join(rows) + "\n" + note


def render_full_map_breakdown(results: dict[tuple[float, float], dict[str, object]]) -> str:
    """The full-map search cell by cell: the smallest team, its map time, and every trial."""
    head = (
        "| length m | res mm^2/px | eq. 7 robots | robots needed | map time (min) | wall mapped "
        "| propellant per robot kg (team used) | reach m / needed m | teams run (robots: mapped) "
        "| why no team |"
    )
    rows = [head, "|" + "---:|" * 8 + "---|---|"]
    for (d, r), m in sorted(results.items()):
        need = "none" if m["robots"] is None else str(m["robots"])
        tried = ", ".join(f"{n}: {100 * f:.0f} %" for n, _, f, _ in m["trials"]) or "-"
        used = f"{m['fuel_used_kg']:.2f}" if np.isfinite(m["fuel_used_kg"]) else "-"
        rows.append(
            f"| {d:g} | {r:g} | {m['chain_robots']} | {need} | "
            f"{m['map_time_min']:.1f} | {_pct(m['delivered_fraction'])} | "
            f"{m['propellant_kg']:g} ({used}) | "
            f"{m['reach_m']:.0f} / {m['need_m']:.0f} | {tried} | {m['reason'] or '-'} |"
        )
    note = (
        "\nrobots needed: the smallest team whose mission maps the goal within the propellant "
        "budget (`missions.plan.smallest_team`; none: no team up to the planner's bound can). "
        "reach: one robot's propellant reach from the foot of the shaft along the centreline, "
        "an upper bound for every team (robots cannot refuel); a cell beyond it runs no "
        "mission. map time: the smallest team's.\n"
    )
    return "\n".join(rows) + "\n" + note


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %" if np.isfinite(x) else "-"


def render_breakdown(results: dict[tuple[float, float], dict[str, object]]) -> str:
    """Where each simulated cell's time goes, as a markdown table (minutes unless marked)."""
    head = (
        "| length m | res mm^2/px | robots | map time | panoramas | imaging | explorer hops "
        "| waiting | data tail | wall mapped | propellant short |"
    )
    rows = [head, "|" + "---:|" * 11]
    for (d, r), m in sorted(results.items()):
        imaging = 60.0 * m["panoramas"] / 60.0
        # Negative when the last images were stranded out of radio reach: no tail then.
        tail = max(m["last_delivery_s"] - m["last_image_s"], 0.0) / 60.0
        hops = m["explorer_hop_s"] / 60.0
        waiting = m["map_time_min"] - imaging - hops - tail
        rows.append(
            f"| {d:g} | {r:g} | {m['robots']} | {m['map_time_min']:.1f} | "
            f"{m['panoramas']} | {imaging:.1f} | {hops:.1f} | {waiting:.1f} | "
            f"{tail:.1f} | {100 * m['delivered_fraction']:.0f} % | "
            f"{m['fuel_shortfall_kg']:.2f} kg ({m['robots_short_of_fuel']} robots) |"
        )
    note = (
        "\nmap time = imaging + explorer hops + waiting (descent, waiting for relays) + data "
        "tail (last image to Base 0). wall mapped: share of the wall the rig could image at "
        "that resolution from the floor. propellant short: beyond the Table 1 budget "
        "(0.5 kg per robot), which the paper's Table 4 ignores.\n"
    )
    return "\n".join(rows) + "\n" + note
