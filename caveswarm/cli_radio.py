"""`caveswarm relays`: how many robots a cave's relay chain needs, where they stand, vs eq. 7."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import click
import numpy as np

from caveswarm.cave.spec import PRESETS
from caveswarm.errors import ConfigError
from caveswarm.inputs import check_seed

FORMATS = ("text", "json", "csv")


def _plan(
    preset_name: str, length_m: float | None, seed: int, range_m: float, cave_path: str | None
) -> tuple[Any, Any]:
    from caveswarm.cave import generate, load_cave, preset
    from caveswarm.radio.relays import MAX_RANGE_M, MIN_RANGE_M, RANGE_ALLOWED, plan_relays

    if not MIN_RANGE_M <= range_m <= MAX_RANGE_M:  # NaN fails both
        raise ConfigError("--range", range_m, RANGE_ALLOWED)
    check_seed(seed, "--seed")
    if cave_path is not None:
        if not cave_path.strip():
            raise ConfigError("--cave", cave_path, "must be the path of a saved cave")
        cave = load_cave(cave_path)
    else:
        overrides = {} if length_m is None else {"length_m": float(length_m)}
        cave = generate(preset(preset_name, **overrides), seed=seed)
    return cave, plan_relays(cave, range_m=range_m)


def _rows(cave: Any, plan: Any) -> list[dict[str, object]]:
    hop = plan.hop_lengths_m(np.asarray(cave.base1), np.asarray(cave.base0))
    rows = []
    for k in range(plan.n_relays):
        lt = int(plan.links_to[k])
        rows.append(
            {
                "relay": k,
                "passage": "shaft" if plan.passage[k] < 0 else int(plan.passage[k]),
                "station_m": None if plan.passage[k] < 0 else round(float(plan.station_m[k]), 3),
                "x_m": round(float(plan.positions_m[k, 0]), 3),
                "y_m": round(float(plan.positions_m[k, 1]), 3),
                "z_m": round(float(plan.positions_m[k, 2]), 3),
                "hop_m": round(float(hop[k]), 3),
                "links_to": {-1: "base1", -2: "base0"}.get(lt, lt),
            }
        )
    return rows


@click.command("relays")
@click.option(
    "--preset",
    "preset_name",
    default="paper",
    show_default=True,
    help=f"Cave preset ({', '.join(PRESETS)}).",
)
@click.option(
    "--length",
    "length_m",
    type=float,
    default=None,
    help="Main passage length in metres (default: the preset's).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Cave generation seed.")
@click.option(
    "--range",
    "range_m",
    type=float,
    default=30.0,
    show_default=True,
    help="Radio range in metres (the paper's 30 m).",
)
@click.option(
    "--cave",
    "cave_path",
    default=None,
    help="A saved cave (.glb/.ply/.obj/.stl with its .json) instead of a preset.",
)
@click.option("--format", "fmt", default="text", show_default=True, help="text, json or csv.")
def relays_cmd(
    preset_name: str,
    length_m: float | None,
    seed: int,
    range_m: float,
    cave_path: str | None,
    fmt: str,
) -> None:
    """Plan the relay chain of a cave and compare its robot count with the paper's eq. 7."""
    if fmt not in FORMATS:
        raise ConfigError("relays.format", fmt, f"must be one of {', '.join(FORMATS)}")
    cave, plan = _plan(preset_name, length_m, seed, range_m, cave_path)
    rows = _rows(cave, plan)
    d = plan.main_length_m
    summary = {
        "cave": cave_path or preset_name,
        "seed": int(getattr(cave, "seed", seed)),
        "main_length_m": d,
        "passages": len(cave.passages),
        "range_m": plan.range_m,
        "robots": plan.n_robots,
        "relays": plan.n_relays,
        "shaft_relays": plan.shaft_relays,
        "eq7_robots": plan.eq7,
        "difference": plan.n_robots - plan.eq7,
        "complete": plan.complete,
    }
    if fmt == "json":
        click.echo(json.dumps({**summary, "relay_positions": rows}, indent=2))
        return
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.DictWriter(
            buf, fieldnames=list(rows[0]) if rows else ["relay"], lineterminator="\n"
        )
        w.writeheader()
        w.writerows(rows)
        click.echo(buf.getvalue(), nl=False)
        return
    click.echo(
        f"cave: {summary['cave']} (seed {summary['seed']}), main passage {d:g} m, "
        f"{summary['passages']} passage(s), radio range {plan.range_m:g} m"
    )
    extra = f", {plan.shaft_relays} in the shaft" if plan.shaft_relays else ""
    click.echo(f"robots needed: {plan.n_robots} (Base 0 + Base 1 + {plan.n_relays} relays{extra})")
    diff = plan.n_robots - plan.eq7
    click.echo(
        f"paper eq. 7, ceil(d/{plan.range_m:g}) + 2 with d = {d:g} m: {plan.eq7} "
        f"(plan {'+' if diff >= 0 else ''}{diff})"
    )
    if not plan.complete:
        click.echo("warning: some passage end could not be reached (sight lost within 1 um)")
    click.echo(
        f"{'relay':>5} {'passage':>7} {'station_m':>10} {'x_m':>9} {'y_m':>9} "
        f"{'z_m':>7} {'hop_m':>6}  links_to"
    )
    for r in rows:
        st = "-" if r["station_m"] is None else f"{r['station_m']:.2f}"
        click.echo(
            f"{r['relay']:>5} {r['passage']!s:>7} {st:>10} {r['x_m']:>9.2f} "
            f"{r['y_m']:>9.2f} {r['z_m']:>7.2f} {r['hop_m']:>6.2f}  {r['links_to']}"
        )
