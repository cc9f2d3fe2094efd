"""The `caveswarm` command. Any `CaveswarmError` becomes one line on stderr and exit status 2."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import click

from caveswarm import __version__
from caveswarm.cave.spec import PRESETS
from caveswarm.errors import CaveswarmError
from caveswarm.inputs import check_seed
from caveswarm.outputs import check_output

_FIELD_HELP = {
    "body": "planetary body: mars, moon or earth (sets gravity for the robots)",
    "length_m": "main passage length from the skylight (m)",
    "width_m": "passage width (m)",
    "height_m": "passage height, floor to crown (m)",
    "floor_fraction": "flat floor width as a fraction of the passage width",
    "roof_exponent": "roof arch superellipse exponent (2 elliptical, larger boxier)",
    "sinuosity": "passage length over straight distance (1 = straight)",
    "min_bend_radius_m": "tightest bend of the centreline (m)",
    "meander_wavelength_m": "typical meander wavelength (m)",
    "grade": "mean slope along the passage (rise/run; negative = downhill)",
    "roughness_amp_m": "peak wall roughness amplitude (m)",
    "roughness_wavelength_m": "typical roughness wavelength (m)",
    "n_branches": "number of side branches",
    "branch_length_m": "length of each side branch (m)",
    "branch_scale": "branch width and height as a fraction of the main passage's",
    "skylight_depth_m": "depth of the vertical entrance, surface to floor (m)",
    "skylight_radius_m": "radius of the vertical entrance (m)",
    "boulders_per_100m": "breakdown boulders per 100 m of passage",
    "boulder_radius_min_m": "smallest boulder radius (m)",
    "boulder_radius_max_m": "largest boulder radius (m)",
    "robot_radius_m": "robot radius the passages must clear (m)",
    "clearance_margin_m": "extra clearance around the robot (m)",
    "station_step_m": "mesh ring spacing along the passage (m)",
    "ring_vertices": "mesh vertices per cross-section ring",
}


def _option_name(field: str) -> str:
    return "--" + field.removesuffix("_m").replace("_", "-")


def spec_options(func):
    """Decorate a command with one option per `CaveSpec` field (overrides of the preset)."""
    from caveswarm.cave.spec import CaveSpec

    for f in reversed(dataclasses.fields(CaveSpec)):
        kind = {"int": int, "str": str}.get(f.type, float)
        func = click.option(
            _option_name(f.name),
            f.name,
            type=kind,
            default=None,
            help=_FIELD_HELP.get(f.name, f.name),
        )(func)
    return func


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="caveswarm")
def cli() -> None:
    """caveswarm: teams of SphereX hopping robots exploring and mapping lava tubes.

    Every command takes --help. Errors in what you give are reported in one line (exit 2).
    """


@cli.command("generate")
@click.option(
    "--preset",
    "preset_name",
    default="paper",
    show_default=True,
    help=f"cave preset: {', '.join(PRESETS)}",
)
@click.option("--seed", type=int, default=0, show_default=True, help="random seed")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="write the mesh (.glb .ply .obj .stl) and a .json sidecar",
)
@click.option(
    "--preview",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="write a plan view and long section figure (.png .pdf .svg)",
)
@spec_options
def generate_cmd(
    preset_name: str, seed: int, output: Path | None, preview: Path | None, **overrides: object
) -> None:
    """Generate a lava tube and print its summary (length, volume, area, clearance)."""
    from caveswarm.cave import generate, preset
    from caveswarm.cave.cave import MESH_FORMATS

    check_seed(seed, "--seed")
    spec = preset(preset_name, **{k: v for k, v in overrides.items() if v is not None})
    if output is not None:
        check_output(output, "--output", suffixes=MESH_FORMATS)
    if preview is not None:
        check_output(preview, "--preview", suffixes=(".png", ".pdf", ".svg"))
    t0 = time.perf_counter()
    cave = generate(spec, seed)
    cave.centerline, cave.footprint  # noqa: B018 - part of a ready cave, so part of the time
    build_s = time.perf_counter() - t0
    summary = cave.summary()
    rows = [
        ("preset", preset_name),
        ("seed", seed),
        ("body", spec.body),
        ("main passage (m)", f"{spec.length_m:,.0f}"),
        ("all passages (m)", f"{summary['total_passage_m']:,.0f}"),
        ("branches", summary["branches"]),
        ("boulders", summary["boulders"]),
        ("volume (m^3)", f"{summary['volume_m3']:,.0f}"),
        ("wall area (m^2)", f"{summary['wall_area_m2']:,.0f}"),
        ("faces", f"{summary['faces']:,}"),
        ("min centreline clearance (m)", f"{summary['min_clearance_m']:.3f}"),
        ("ray backend", cave.ray_backend),
        ("build time (s)", f"{build_s:.2f}"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        click.echo(f"{k:<{width}}  {v}")
    if output is not None:
        cave.save(output)
        click.echo(f"wrote {output} (+ {output.name}.json)")
    if preview is not None:
        from caveswarm.viz.cave_figures import cave_preview

        cave_preview(cave, preview)
        click.echo(f"wrote {preview}")


def _register() -> None:
    """Each layer's commands live beside it (cli_<layer>.py); the group collects them here."""
    from caveswarm.cli_mapping import table4_cmd
    from caveswarm.cli_physics import figures_cmd, propellants_cmd, register_figure
    from caveswarm.cli_plan import plan_cmd
    from caveswarm.cli_radio import relays_cmd
    from caveswarm.cli_sim import simulate_cmd
    from caveswarm.cli_sweep import report_cmd, sweep_cmd
    from caveswarm.cli_view import view_cmd
    from caveswarm.viz.mapping_figures import FIGURES

    for cmd in (table4_cmd, simulate_cmd, propellants_cmd, relays_cmd, figures_cmd, sweep_cmd,
                report_cmd, plan_cmd, view_cmd):
        cli.add_command(cmd)
    for name, fn in FIGURES.items():
        register_figure(_into_dir(name, fn))


def _into_dir(name: str, fn):
    """Adapt a figure written to a file path to `caveswarm figures`' folder convention."""

    def write(out_dir: Path) -> list[Path]:
        return [fn(out_dir / f"{name}.png")]

    write.__name__ = name
    return write


class _NonEmptyPath(click.Path):
    """A click.Path that refuses an empty value: click reads "" as Path(""), the current
    folder, so `--out ''` would otherwise write into wherever the command was started."""

    def convert(self, value, param, ctx):
        if isinstance(value, str) and not value.strip():
            self.fail("must not be empty", param, ctx)
        return super().convert(value, param, ctx)


def _guard_paths(group: click.Group) -> None:
    """Every path argument and option of every command refuses "" (`_NonEmptyPath`): done on
    the whole group, so a command added later gets it too."""
    for command in group.commands.values():
        if isinstance(command, click.Group):
            _guard_paths(command)
        for param in command.params:
            if type(param.type) is click.Path:
                param.type.__class__ = _NonEmptyPath


_register()
_guard_paths(cli)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: user mistakes are one line and exit status 2, never a traceback.

    Click's usage errors (a bad option value, an unknown option or command) get the same one
    line as a `CaveswarmError`, with the command's --help named instead of its usage block, so
    every command registered in `cli` has this without code of its own."""
    _guard_paths(cli)  # commands registered since import
    try:
        cli.main(args=argv, prog_name="caveswarm", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.exceptions.NoArgsIsHelpError as exc:  # a bare group: its help, as click does
        click.echo(exc.ctx.get_help() if exc.ctx else exc.format_message(), err=True)
        sys.exit(2)
    except click.UsageError as exc:
        command = exc.ctx.command_path if exc.ctx else "caveswarm"
        message = " ".join(exc.format_message().split()).rstrip(".")
        click.echo(f"{command}: error: {message} (see '{command} --help')", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        click.echo(f"caveswarm: error: {' '.join(exc.format_message().split())}", err=True)
        sys.exit(2)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(1)
    except CaveswarmError as exc:
        click.echo(f"caveswarm: error: {_one_line(str(exc))}", err=True)
        sys.exit(2)
    except OSError as exc:
        # What the system refused (a disk that filled up, a file that vanished) after the
        # checks passed: the reason in one line, not a traceback.
        where = f" ({exc.filename})" if exc.filename else ""
        click.echo(f"caveswarm: error: {exc.strerror or exc}{where}", err=True)
        sys.exit(2)


def _one_line(text: str) -> str:
    """A message on one line: values quoted from files may hold newlines."""
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    main()
