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
    "mission": {"policy": "bucket_brigade", "policy_params": {"stops": "paper"},
                "coverage_fraction": 1.0},
}


def cell_scenario(length_m: float, res_mm2_per_px: float, seed: int = 0,
                  stops: str = "paper", overrides: dict | None = None) -> Scenario:
    """The scenario of one cell; `overrides` (dotted scenario fields) change the cave, the
    team or the faults for the same table beyond the paper (another preset, losses, ...)."""
    for key in overrides or {}:
        for cell_key, option in CELL_FIELDS.items():
            if key == cell_key or key.startswith(cell_key + "."):
                raise ConfigError("--set", key, f"is set by each cell of the table; use {option}")
    return Scenario.from_dict(CELL_BASE).with_overrides({
        **(overrides or {}), "cave.length_m": float(length_m),
        "mission.resolution_mm2_per_px": float(res_mm2_per_px), "seed": int(seed),
        "mission.policy_params": {"stops": stops}})


def run_cell(args: tuple) -> dict[str, object]:
    """One cell's mission (a top-level function, so worker processes can run it)."""
    from caveswarm.missions import run_mission

    length_m, res, seed, stops, *rest = args
    overrides = rest[0] if rest else None
    m = run_mission(cell_scenario(length_m, res, seed, stops, overrides), explorer_metrics=True)
    m["length_m"], m["res_mm2_per_px"] = float(length_m), float(res)
    m["map_time_min"] = m["map_time_s"] / 60.0
    return m


def simulate_cells(lengths_m, resolutions, seed: int = 0, stops: str = "paper",
                   workers: int | None = None, progress: bool = True,
                   overrides: dict | None = None
                   ) -> dict[tuple[float, float], dict[str, object]]:
    """Run every (length, resolution) cell in worker processes, with a progress bar.

    The results do not depend on the number of workers: each cell is its own seeded mission.
    """
    for d in lengths_m:  # every cell is checked before the first starts
        for r in resolutions:
            cell_scenario(d, r, seed, stops, overrides)
    cells = [(float(d), float(r), seed, stops, overrides) for d in lengths_m
             for r in resolutions]
    # Longest first: the pool's tail is then short cells, not one long one.
    cells.sort(key=lambda c: -c[0] / np.sqrt(c[1]))
    workers = workers or os.cpu_count() or 1
    out: dict[tuple[float, float], dict[str, object]] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cells), desc="simulating Table 4", unit="cell", leave=False)
    if workers == 1:
        results = map(run_cell, cells)
    else:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(cells)))
        results = pool.map(run_cell, cells)
    try:
        for m in results:
            out[(m["length_m"], m["res_mm2_per_px"])] = m
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()
        if workers != 1:
            pool.shutdown()
    return out


def simulated_model(results: dict[tuple[float, float], dict[str, object]]):
    """A Table 4 map-time model (`mapping.feasibility.MapTimeModel`) backed by finished runs."""
    from caveswarm.mapping.feasibility import MapTimeModel

    def fn(length_m, res, setup):
        d, r = np.broadcast_arrays(length_m, res)
        return np.vectorize(lambda a, b: results[(float(a), float(b))]["map_time_min"])(d, r)

    return MapTimeModel(
        name="simulated", label="sim",
        description="world simulation: bucket-brigade team, a panorama every 2R, map time when "
                    "the last image reaches Base 0",
        assumptions=("the paper's cave: straight 4 m x 3 m tube on Mars with a 10 m skylight",
                     "robots: eq. 7 (relay chain plan); relays deploy in parallel",
                     "one explorer images on the centreline every 2R (eq. 8's stops)",
                     "propellant counted but not limiting (Table 4 ignores it)",
                     "1 Mbit/s links, store-and-forward to Base 0"),
        fn=fn)


def render_breakdown(results: dict[tuple[float, float], dict[str, object]]) -> str:
    """Where each simulated cell's time goes, as a markdown table (minutes unless marked)."""
    head = ("| length m | res mm^2/px | robots | map time | panoramas | imaging | explorer hops "
            "| waiting | data tail | wall mapped | propellant short |")
    rows = [head, "|" + "---:|" * 11]
    for (d, r), m in sorted(results.items()):
        imaging = 60.0 * m["panoramas"] / 60.0
        # Negative when the last images were stranded out of radio reach: no tail then.
        tail = max(m["last_delivery_s"] - m["last_image_s"], 0.0) / 60.0
        hops = m["explorer_hop_s"] / 60.0
        waiting = m["map_time_min"] - imaging - hops - tail
        rows.append(f"| {d:g} | {r:g} | {m['robots']} | {m['map_time_min']:.1f} | "
                    f"{m['panoramas']} | {imaging:.1f} | {hops:.1f} | {waiting:.1f} | "
                    f"{tail:.1f} | {100 * m['delivered_fraction']:.0f} % | "
                    f"{m['fuel_shortfall_kg']:.2f} kg ({m['robots_short_of_fuel']} robots) |")
    note = ("\nmap time = imaging + explorer hops + waiting (descent, waiting for relays) + data "
            "tail (last image to Base 0). wall mapped: share of the wall the rig could image at "
            "that resolution from the floor. propellant short: beyond the Table 1 budget "
            "(0.5 kg per robot), which the paper's Table 4 ignores.\n")
    return "\n".join(rows) + "\n" + note
