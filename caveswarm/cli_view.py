"""`caveswarm view`: the 3D page of a mission (a `simulate --out` folder) or of a cave file.

Registered in the main group by `caveswarm/cli.py`.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from caveswarm.errors import ConfigError


@click.command("view")
@click.argument("source", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="the page to write [default: RUN_DIR/mission.html, or CAVE.html beside a cave file]",
)
@click.option(
    "--frames",
    type=int,
    default=None,
    help="times of the mission the slider steps through [default: 240]",
)
@click.option(
    "--max-faces",
    type=int,
    default=None,
    help="draw a mesh decimated to at most this many faces above it [default: 500,000]",
)
def view_cmd(source: Path, output: Path | None, frames: int | None, max_faces: int | None) -> None:
    """Write a self-contained 3D page (HTML, works offline) of SOURCE and print its path.

    SOURCE is a folder written by `caveswarm simulate --out` (the mission: coverage, team,
    radio and faults over time) or a cave file written by `caveswarm generate -o` (the cave
    with its passages, centrelines and clearance).
    """
    from caveswarm.outputs import check_output
    from caveswarm.viz.viewer import DEFAULT_FRAMES, DISPLAY_FACE_LIMIT, PAGE_FILE

    if frames is not None and not 2 <= frames <= 5000:
        raise ConfigError("--frames", frames, "must be in [2, 5000]")
    if max_faces is not None and max_faces < 1000:
        raise ConfigError("--max-faces", max_faces, "must be >= 1000")
    max_faces = max_faces or DISPLAY_FACE_LIMIT
    if source.is_dir():
        out = output or source / PAGE_FILE
        check_output(out, "--output", suffixes=(".html",))
        path = _mission(source, out, frames or DEFAULT_FRAMES, max_faces)
    elif source.is_file():
        out = output or source.with_suffix(".html")
        check_output(out, "--output", suffixes=(".html",))
        path = _cave(source, out, max_faces)
    else:
        raise ConfigError(
            "source", str(source), "no such folder or file (a `simulate --out` folder or a cave)"
        )
    size = path.stat().st_size
    click.echo(f"wrote {path} ({size / 1e6:.1f} MB); open it in a browser")


def _mission(run_dir: Path, out: Path, frames: int, max_faces: int) -> Path:
    from caveswarm.config import Scenario
    from caveswarm.sim.events import EventLog
    from caveswarm.sim.world import World
    from caveswarm.viz.viewer import FACE_FILE, FaceRecord, mission_page

    summary_path, log_path = run_dir / "summary.json", run_dir / "events.jsonl"
    for p in (summary_path, log_path):
        if not p.is_file():
            raise ConfigError(
                "source", str(run_dir), f"has no {p.name} (not a `caveswarm simulate --out` folder)"
            )
    try:
        record = json.loads(summary_path.read_text())
        scenario = Scenario.model_validate(record["scenario"])
        summary = record["summary"]
        t_end = float(summary["time_s"])
        outcome = str(summary.get("outcome", ""))
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(
            "source", str(summary_path), f"is not a mission summary ({exc})"
        ) from None
    faces = FaceRecord.load(run_dir / FACE_FILE)  # before the World: a missing file is quick
    world = World(scenario)  # never stepped: the cave, the team and the radio model
    faces.check(len(world.cave.mesh.faces), run_dir)
    log = EventLog.load(log_path)
    return mission_page(world, log, faces, out, t_end, outcome, frames=frames, max_faces=max_faces)


def _cave(path: Path, out: Path, max_faces: int) -> Path:
    from caveswarm.cave import load_cave
    from caveswarm.viz.viewer import cave_page

    return cave_page(load_cave(path), out, max_faces=max_faces)
