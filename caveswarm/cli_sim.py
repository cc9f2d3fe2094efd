"""`caveswarm simulate`: one mission, with a progress bar, a summary table and (with --out) its
event log, summary and figures.

Registered in the main group by `caveswarm/cli.py` (``cli.add_command(simulate_cmd)``).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import click

from caveswarm.errors import ConfigError
from caveswarm.outputs import check_output

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_SET_HELP = "dotted.field=value, e.g. cave.length_m=500 or mission.policy_params.stops=paper"


def parse_sets(items: tuple[str, ...]) -> dict[str, Any]:
    """`--set` items to {dotted field: value}. Values are TOML (numbers, true, "text", [..]);
    anything that is not TOML is taken as a bare string (stops=paper)."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not eq or not _KEY.match(key) or not text:
            raise ConfigError("--set", item, f"must be {_SET_HELP}")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out[key] = value
    return out


def _policy_names() -> list[str]:
    from caveswarm.policies import POLICIES

    return list(POLICIES)


@click.command("simulate")
@click.argument("scenario")
@click.option(
    "--policy",
    default=None,
    help="team policy: bucket_brigade, fuel_aware, frontier or random [default: the scenario's]",
)
@click.option("--seed", type=int, default=None, help="random seed [default: the scenario's]")
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="FIELD=VALUE",
    help=f"override a scenario field (repeatable): {_SET_HELP}",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=Path),
    default=None,
    help="write summary.json, events.jsonl, coverage_vs_time.csv, the figures and "
    "mission.gif into this folder",
)
@click.option("--no-animation", is_flag=True, help="skip the animation (the slowest output)")
@click.option("--quiet", is_flag=True, help="no progress bar")
def simulate_cmd(
    scenario: str,
    policy: str | None,
    seed: int | None,
    sets: tuple[str, ...],
    out_dir: Path | None,
    no_animation: bool,
    quiet: bool,
) -> None:
    """Run one mission of SCENARIO (a TOML file, or a name in scenarios/) and summarise it.

    The progress bar shows the mission clock and the wall fraction delivered to Base 0 (only
    delivered data counts as mapped).
    """
    from caveswarm.config import Scenario

    overrides = parse_sets(sets)
    if policy is not None:
        if policy not in _policy_names():
            raise ConfigError("--policy", policy, f"must be one of {', '.join(_policy_names())}")
        overrides["mission.policy"] = policy
    if seed is not None:
        if not 0 <= seed < 2**63:
            raise ConfigError("--seed", seed, "must be in [0, 2^63)")
        overrides["seed"] = seed
    path = Path(scenario)
    if (path.suffix and not path.exists()) or path.is_dir():
        raise ConfigError(
            "scenario", scenario, "no such scenario file (a .toml path, or a name in scenarios/)"
        )
    if out_dir is not None:
        check_output(out_dir, "--out", kind="dir")
    sc = Scenario.load(path).with_overrides(overrides)

    from caveswarm.missions import make_policy
    from caveswarm.sim.run import run_world
    from caveswarm.sim.world import World

    team_policy = make_policy(sc.mission.policy, sc.mission.policy_params,
                              sc.mission.operations)
    world = World(sc)
    progress = _Progress(world, quiet)
    try:
        run_world(world, team_policy, progress=progress)
    finally:
        progress.close()
    from caveswarm.sim.diagnosis import diagnose

    summary = world.summary()
    diagnosis = diagnose(world, scenario)
    click.echo(render_summary(sc, summary, diagnosis))
    if out_dir is not None:
        written = write_outputs(world, sc, summary, out_dir, not no_animation, diagnosis=diagnosis)
        click.echo(f"wrote {len(written)} files to {out_dir}: {', '.join(written)}")


class _Progress:
    """tqdm bar of the wall fraction delivered to Base 0 (up to the goal), with the mission
    clock beside it."""

    def __init__(self, world, quiet: bool) -> None:
        from tqdm import tqdm

        goal = 100.0 * world.scenario.mission.coverage_fraction
        self.bar = (
            None
            if quiet
            else tqdm(
                total=goal,
                desc="delivered to Base 0",
                file=sys.stderr,
                leave=False,
                bar_format="{desc} {n:.0f}/{total:.0f}% |{bar}| {postfix} [{elapsed}]",
            )
        )

    def __call__(self, world) -> None:
        if self.bar is not None:
            self.bar.n = min(100.0 * world.delivered_fraction, self.bar.total)
            self.bar.set_postfix_str(f"mission time {_hms(world.t)}", refresh=False)
            self.bar.update(0)  # redraws at most every tqdm.mininterval

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _hms(t_s: float) -> str:
    t = int(round(t_s))
    return f"{t // 3600:d}:{t // 60 % 60:02d}:{t % 60:02d}"


def render_summary(sc, s: dict[str, Any], diagnosis: dict[str, Any] | None = None) -> str:
    """The summary table printed after a mission; with a `sim.diagnosis` of a mission short
    of its goal, the limits it ran into, how far it got and the `plan` command to try."""
    rows = [
        ("scenario", f"{sc.name} (seed {sc.seed}, policy {sc.mission.policy})"),
        ("outcome", s["outcome"]),
        ("mission time", f"{_hms(s['time_s'])} ({s['time_s'] / 60:.1f} min)"),
        ("robots", f"{s['robots']} ({s['mobile_robots']} mobile + Base 0 and Base 1)"),
        (
            "coverage delivered",
            f"{s['delivered_fraction']:.1%} of the target walls at <= "
            f"{sc.mission.resolution_mm2_per_px:g} mm^2/px (goal "
            f"{sc.mission.coverage_fraction:.0%})",
        ),
        ("coverage imaged", f"{s['imaged_fraction']:.1%}"),
        (
            "fuel used",
            f"{s['fuel_used_kg']:.3f} kg (most by one robot {s['max_fuel_used_kg']:.3f} kg)",
        ),
        (
            "bytes delivered",
            f"{s['bytes_delivered'] / 1e6:,.1f} MB of "
            f"{s['bytes_generated'] / 1e6:,.1f} MB imaged "
            f"({s['bytes_dropped'] / 1e6:,.1f} MB lost)",
        ),
        ("hops, panoramas", f"{s['hops']}, {s['panoramas']}"),
        ("failures", f"{s['failed']} robots failed, {s['hard_landings']} hard landings"),
    ]
    if diagnosis is not None and not diagnosis["goal_reached"]:
        rows += [("limit", lim["text"]) for lim in diagnosis["limits"]]
        rows += [("got to", diagnosis["reach"]["text"]), ("try", diagnosis["suggest"])]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def write_outputs(
    world,
    sc,
    summary: dict[str, Any],
    out_dir: Path,
    animation: bool,
    diagnosis: dict[str, Any] | None = None,
) -> list[str]:
    """Every output into a staging folder beside `out_dir`, then moved in: an interrupted run
    leaves no half-written folder (and each file is replaced whole)."""
    from caveswarm.sim.replay import FaceTimes, coverage_curve
    from caveswarm.viz.mission_figures import mission_figures

    parent = out_dir.resolve().parent if not out_dir.exists() else out_dir.resolve()
    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=parent))
    try:
        record = {
            "scenario": sc.model_dump(mode="json"),
            "summary": _jsonable(summary),
            "time_breakdown_robot_s": world.time_breakdown(),
            "steps": getattr(world, "steps", None),
            "diagnosis": diagnosis,
        }
        (stage / "summary.json").write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        world.log.save(stage / "events.jsonl")
        times = FaceTimes.from_world(world)
        t, imaged, delivered = coverage_curve(times, world.coverage.area_m2, world.target_mask)
        lines = ["t_s,imaged_fraction,delivered_fraction"]
        lines += [f"{a:.3f},{b:.6f},{c:.6f}" for a, b, c in zip(t, imaged, delivered, strict=True)]
        (stage / "coverage_vs_time.csv").write_text("\n".join(lines) + "\n")
        mission_figures(world, stage, animation=animation)
        _write_page(world, sc, times, stage)
        names = sorted(p.name for p in stage.iterdir() if not p.name.startswith("."))
        if not out_dir.exists():
            os.chmod(stage, 0o777 & ~_umask())
            os.rename(stage, out_dir)
        else:
            for name in names:
                os.replace(stage / name, out_dir / name)
        return names
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _write_page(world, sc, times, stage: Path) -> None:
    """Per-face times and resolutions (faces.npz, what `caveswarm view` reads) and the 3D page
    (mission.html). Links are recomputed by a fresh World sharing the cave."""
    from caveswarm.sim.world import World
    from caveswarm.viz.viewer import FACE_FILE, PAGE_FILE, FaceRecord, mission_page

    faces = FaceRecord.from_world(world, times)
    faces.save(stage / FACE_FILE)
    calc = World(sc, cave=world.cave, options=world.options)
    mission_page(calc, world.log, faces, stage / PAGE_FILE, world.t, world.outcome)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    """Summary values as JSON (inf and NaN as null)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        elif hasattr(v, "item"):
            v = v.item()
        out[k] = v
    return out


if __name__ == "__main__":  # pragma: no cover - before registration: caveswarm + simulate
    from caveswarm.cli import cli, main

    cli.add_command(simulate_cmd)
    main()
