"""`caveswarm table4`: the paper's Table 4 from its equations, beside the paper's numbers.

Registered in the main group by `caveswarm/cli.py` (``main.add_command(table4_cmd)``).
"""

from __future__ import annotations

import re

import click

from caveswarm.errors import ConfigError
from caveswarm.inputs import check_seed
from caveswarm.mapping.feasibility import (
    DEFAULT_MODELS,
    MODELS,
    PAPER_LENGTHS_M,
    PAPER_RES_MM2_PER_PX,
    SIMULATED_MODELS,
    table4,
)
from caveswarm.mapping.table import FORMATS, render
from caveswarm.outputs import check_output

_NUMBER = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*(km|m)?\s*$")


def parse_lengths_m(text: str) -> list[float]:
    """'250,500,1km,2 km' -> metres; a bare number is metres."""
    out = []
    for part in text.split(","):
        m = _NUMBER.match(part)
        if not m or float(m.group(1)) <= 0.0:
            raise ConfigError(
                "--lengths",
                text,
                "comma-separated positive lengths in m (or with km), e.g. 250,1km",
            )
        out.append(float(m.group(1)) * (1000.0 if m.group(2) == "km" else 1.0))
    return out


def parse_resolutions(text: str) -> list[float]:
    """'5,10,20' -> mm^2 per pixel."""
    out = []
    for part in text.split(","):
        m = _NUMBER.match(part)
        if not m or m.group(2) or float(m.group(1)) <= 0.0:
            raise ConfigError(
                "--resolutions", text, "comma-separated positive mm^2/px values, e.g. 5,10,20"
            )
        out.append(float(m.group(1)))
    return out


def parse_models(values: tuple[str, ...]) -> list[str]:
    """Repeated and/or comma-separated model names, in order, without duplicates."""
    names: list[str] = []
    for value in values:
        for name in value.split(","):
            name = name.strip()
            if name not in MODELS:
                raise ConfigError("--model", name, f"must be one of {', '.join(sorted(MODELS))}")
            if name not in names:
                names.append(name)
    return names


def parse_sets(sets: tuple[str, ...]) -> dict[str, object]:
    """`FIELD=VALUE` pairs with TOML values (bare words are strings): dotted overrides."""
    import tomllib

    out: dict[str, object] = {}
    for item in sets:
        field, sep, text = item.partition("=")
        if not sep or not field.strip():
            raise ConfigError("--set", item, "must be FIELD=VALUE, e.g. cave.sinuosity=1.2")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out[field.strip()] = value
    return out


def _default(values: object) -> str:
    return ",".join(f"{v:g}" for v in values)  # type: ignore[attr-defined]


@click.command("table4")
@click.option(
    "--lengths",
    default=_default(PAPER_LENGTHS_M),
    show_default=True,
    help="cave lengths, m (or with km), comma-separated; the paper's text also speaks of 5 km",
)
@click.option(
    "--resolutions",
    default=_default(PAPER_RES_MM2_PER_PX),
    show_default=True,
    help="image resolutions, mm^2 per pixel (the paper's 'mm/pixel'), comma-separated",
)
@click.option(
    "--format",
    "fmt",
    default="markdown",
    show_default=True,
    help=f"output format: {', '.join(FORMATS)}",
)
@click.option(
    "--model",
    "models",
    multiple=True,
    help=f"map-time model(s), repeatable or comma-separated: {', '.join(MODELS)} "
    f"[default: {','.join(DEFAULT_MODELS)}]",
)
@click.option(
    "--plot",
    "plot_path",
    default=None,
    metavar="FILE",
    help="also draw map time against resolution per length with the paper's points (png, pdf, svg)",
)
@click.option("--simulate", is_flag=True,
              help="also run every cell as a world simulation and print where its time goes: "
              "the simulated models named by --model (simulated_paper_ops, simulated, "
              "full_map), or 'simulated' if none is named")
@click.option("--workers", type=int, default=None,
              help="processes for --simulate [default: all cores]")
@click.option("--seed", type=int, default=0, show_default=True, help="seed of the simulated cells")
@click.option("--stops", default="paper", show_default=True,
              help="imaging plan of the simulated cells: paper (every 2R) or coverage (full map)")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE",
              help="override a scenario field of the simulated cells (repeatable), e.g. "
              "cave.preset=mars_pavonis, cave.sinuosity=1.2, team.n_robots=40, "
              "'faults.losses=[{robot=3, t_s=600}]'")
def table4_cmd(
    lengths: str, resolutions: str, fmt: str, models: tuple[str, ...], plot_path: str | None,
    simulate: bool, workers: int | None, seed: int, stops: str, sets: tuple[str, ...],
) -> None:
    """Table 4 of the paper: robots and map time per cave length and image resolution.

    Each cell shows the paper's value beside each model's value and the difference. paper_fit
    is a two-constant fit of the paper's table; eq9_literal is eq. 8-9 as printed with hop
    times from the hop physics; simulated is filled by the world simulation.
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    names = parse_models(models) if models else list(DEFAULT_MODELS)
    d_list, r_list = parse_lengths_m(lengths), parse_resolutions(resolutions)
    runs = None
    if workers is not None and workers < 1:
        raise ConfigError("--workers", workers, "must be >= 1")
    check_seed(seed, "--seed")
    if sets and not (simulate or any(n in SIMULATED_MODELS for n in names)):
        raise ConfigError("--set", sets[0], "only applies to simulated cells (--simulate)")
    if plot_path is not None:
        check_output(plot_path, "--plot", suffixes=(".png", ".pdf", ".svg"))
    if stops not in ("paper", "coverage"):
        raise ConfigError("--stops", stops, "must be paper (every 2R) or coverage (full map)")
    chosen: list = list(names)
    sim_names = [n for n in names if n in SIMULATED_MODELS]
    if simulate and not sim_names:
        sim_names = ["simulated"]  # --simulate alone: today's parallel operations
    if sim_names:
        from caveswarm.missions.table4 import simulate_models, simulated_model

        runs = simulate_models(sim_names, d_list, r_list, seed=seed, workers=workers,
                               stops=stops, overrides=parse_sets(sets))
        chosen = [n for n in chosen if n not in SIMULATED_MODELS] + [
            simulated_model(runs[n], n) for n in sim_names]
    tab = table4(d_list, r_list, models=chosen)
    if plot_path is not None:
        # Imported here: matplotlib costs a second to import and most runs draw nothing.
        from caveswarm.viz.mapping_figures import plot_table4

        plot_table4(tab, plot_path)
    click.echo(render(tab, fmt), nl=False)
    if runs is not None and fmt == "markdown":
        from caveswarm.missions.table4 import render_breakdowns

        click.echo(render_breakdowns(runs))
    if plot_path is not None:
        click.echo(f"plot written to {plot_path}", err=True)
