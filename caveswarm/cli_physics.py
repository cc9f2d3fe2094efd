"""`caveswarm propellants` and `caveswarm figures`.

Registered in the `caveswarm` group (`cli` in `caveswarm/cli.py`)::

    from caveswarm.cli_physics import figures_cmd, propellants_cmd
    cli.add_command(propellants_cmd)
    cli.add_command(figures_cmd)

`figures` runs every function in `figure_functions()`: this layer's figures plus any another
layer adds with `register_figure(fn)` (``fn(out_dir: Path) -> list[Path]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import click

from caveswarm.errors import ConfigError
from caveswarm.outputs import check_output

FigureFn = Callable[[Path], list[Path]]
_EXTRA_FIGURES: list[FigureFn] = []


def register_figure(fn: FigureFn) -> FigureFn:
    """Add a figure function to `caveswarm figures` (usable as a decorator)."""
    if fn not in _EXTRA_FIGURES:
        _EXTRA_FIGURES.append(fn)
    return fn


def figure_functions() -> list[FigureFn]:
    """All figure functions `caveswarm figures` writes, in order."""
    from caveswarm.viz.physics_figures import PHYSICS_FIGURES

    return [*PHYSICS_FIGURES, *_EXTRA_FIGURES]


def propellant_rows(body: str | float = "mars", propellant_kg: float | None = None) -> list[dict]:
    """One dict per catalogue entry: the paper's flight time beside our hover time at the
    configured load, the load the paper's time implies, and 30 m hops the load affords.

    - our hover: t = (Isp g0 / g) ln(m0 / (m0 - mp)) with m0 = dry mass + load (rocket eq.).
    - implied load: mp = m0 (1 - exp(-g t_paper / (Isp g0))) with m0 = the 3 kg robot and
      Mars gravity whatever ``body`` is (FACTS.md's reading), against the budget's capacity.
    - 30 m hops: a 30 m floor-to-floor hop under the paper cave's 3 m ceiling (apex cap
      3 - 0.30 - 0.10 m) with a propulsive landing; hops = floor(dv_available / dv_hop).
    """
    from caveswarm.physics import SphereX, gravity_mps2, load_propellants
    from caveswarm.physics.ballistics import ballistic_min_dv
    from caveswarm.physics.rocket import delta_v_mps, hover_time_s, propellant_for_hover_kg

    g = gravity_mps2(body)
    g_mars = gravity_mps2("mars")  # the paper's flight times are for Mars
    base = SphereX() if propellant_kg is None else SphereX(propellant_kg=propellant_kg)
    hop = ballistic_min_dv(30.0, 0.0, 3.0 - 2 * base.radius_m - 0.10, g)
    dv_hop = 2.0 * float(hop["v0"])  # launch + braking on level floor
    rows = []
    for p in load_propellants().values():
        robot = base.with_(propellant=p.name)
        m0 = robot.wet_mass_kg
        ours = float(hover_time_s(p.isp_s, m0, robot.propellant_kg, g))
        implied = float(
            propellant_for_hover_kg(p.isp_s, base.budget.total_kg, p.paper_flight_time_s, g_mars)
        )
        dv_avail = float(delta_v_mps(p.isp_s, m0, robot.propellant_kg))
        rows.append(
            {
                "name": p.name,
                "kind": p.kind,
                "isp_s": p.isp_s,
                "paper_flight_time_s": p.paper_flight_time_s,
                "our_hover_s": ours,
                "implied_load_kg": implied,
                "fits_budget": implied <= base.budget.max_propellant_kg,
                "dv_available_mps": dv_avail,
                "hops_30m": math.floor(dv_avail / dv_hop) if dv_hop > 0 else 0,
            }
        )
    return rows


def _parse_body(text: str) -> str | float:
    try:
        return float(text)
    except ValueError:
        return text


@click.command("propellants")
@click.option(
    "--body", default="mars", show_default=True, help="mars, moon, earth, or a gravity in m/s^2"
)
@click.option(
    "--propellant-kg",
    type=float,
    default=None,
    help="propellant load (kg); default the full load the budget holds (0.5)",
)
def propellants_cmd(body: str, propellant_kg: float | None) -> None:
    """The propellant catalogue (paper Tables 2-3) beside our rocket-equation numbers."""
    from caveswarm.physics import SphereX, gravity_mps2

    g = gravity_mps2(_parse_body(body))
    load = SphereX().propellant_kg if propellant_kg is None else propellant_kg
    rows = propellant_rows(g, propellant_kg)
    cap = SphereX().budget.max_propellant_kg
    click.echo(
        f"g = {g} m/s^2, robot 3 kg wet at full load, load {load:g} kg (budget holds {cap:g} kg)"
    )
    head = (
        f"{'propellant':<16} {'kind':<15} {'Isp s':>6} {'paper s':>8} {'hover s':>8} "
        f"{'paper-implied kg':>16} {'fits':>5} {'dv m/s':>7} {'30m hops':>9}"
    )
    click.echo(head)
    click.echo("-" * len(head))
    for r in rows:
        click.echo(
            f"{r['name']:<16} {r['kind']:<15} {r['isp_s']:>6.0f} {r['paper_flight_time_s']:>8.0f} "
            f"{r['our_hover_s']:>8.1f} {r['implied_load_kg']:>16.3f} "
            f"{'yes' if r['fits_budget'] else 'no':>5} {r['dv_available_mps']:>7.0f} "
            f"{r['hops_30m']:>9d}"
        )
    click.echo(
        "hover s: rocket-equation hover at this load; paper-implied kg: load a 3 kg robot needs "
        "to hover on Mars for the paper's time (none fits the 0.8 kg propulsion subsystem, "
        "FACTS.md); 30m hops: level 30 m hops under a 3 m ceiling with braking."
    )


@click.command("figures")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("figures"),
    show_default=True,
    help="directory for the PNG files",
)
@click.option(
    "--only", multiple=True, help="write only the figure functions with these names (repeatable)"
)
def figures_cmd(out_dir: Path, only: tuple[str, ...]) -> None:
    """Write the figures: attitude (Fig. 7), navigation (Fig. 8), hop side view, and any other
    layer's registered figures."""
    fns = figure_functions()
    names = [fn.__name__ for fn in fns]
    for name in only:
        if name not in names:
            raise ConfigError("--only", name, f"must be one of {', '.join(names)}")
    check_output(out_dir, "--out", kind="dir")
    out_dir.mkdir(exist_ok=True)
    for fn in fns:
        if only and fn.__name__ not in only:
            continue
        for path in fn(out_dir):
            click.echo(str(path))
