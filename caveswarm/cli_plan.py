"""`caveswarm plan`: is the goal within reach, and what is the smallest team that meets it?

The logic is `caveswarm.missions.plan`; this module parses and checks the options (every bad
value is one `ConfigError` line, exit 2, before anything is simulated) and prints the answer.
Registered in the main group by `caveswarm/cli.py`.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from caveswarm.cli_sim import _hms, parse_sets
from caveswarm.errors import ConfigError


def _whole(text: str | None, field: str, lo: int, hi: int) -> int | None:
    if text is None:
        return None
    try:
        value = int(text.strip())
    except ValueError:
        raise ConfigError(field, text, f"must be a whole number in [{lo}, {hi}]") from None
    if not lo <= value <= hi:
        raise ConfigError(field, text, f"must be a whole number in [{lo}, {hi}]")
    return value


def _loads(items: tuple[str, ...], scenario) -> list[float] | None:
    """--propellant-kg values, each checked against the robot's tank (`SphereX`)."""
    from caveswarm.missions.plan import _robot

    out = []
    for text in items:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < 0:
            raise ConfigError("--propellant-kg", text, "must be a number of kg >= 0")
        try:
            _robot(scenario.with_overrides({"team.propellant_kg": value}))
        except ConfigError as exc:
            raise ConfigError("--propellant-kg", text, exc.allowed) from None
        out.append(value)
    return out or None


def _mobilities(items: tuple[str, ...]) -> list[str] | None:
    from caveswarm.physics.mobility import MOBILITY

    names = list(MOBILITY) if "all" in items else list(dict.fromkeys(items))
    for name in names:
        if name not in MOBILITY:
            raise ConfigError("--mobility", name, f"must be one of {', '.join(MOBILITY)} or all")
    return names or None


@click.command("plan")
@click.argument("scenario")
@click.option(
    "--max-robots",
    default=None,
    metavar="N",
    help="largest team to try, bases included [default: twice the relay chain]",
)
@click.option(
    "--mobility",
    "mobility",
    multiple=True,
    metavar="MODE",
    help="mobility mode to try (repeatable; propulsive, passive, bounce or all) "
    "[default: the scenario's]",
)
@click.option(
    "--propellant-kg",
    "propellant_kg",
    multiple=True,
    metavar="KG",
    help="propellant load to try (repeatable) [default: the scenario's]",
)
@click.option(
    "--workers",
    default="2",
    show_default=True,
    metavar="N",
    help="missions simulated at once (processes)",
)
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="FIELD=VALUE",
    help="override a scenario field (repeatable), as for simulate",
)
@click.option("--check-only", is_flag=True, help="only the closed-form bounds, no simulation")
@click.option("--quiet", is_flag=True, help="no progress bar")
def plan_cmd(scenario: str, max_robots: str | None, mobility: tuple[str, ...],
             propellant_kg: tuple[str, ...], workers: str, sets: tuple[str, ...],
             check_only: bool, quiet: bool) -> None:  # fmt: skip
    """Say whether SCENARIO's goal is within reach, then find by simulation the smallest team
    that meets it (with --mobility / --propellant-kg, over those options too).

    The closed-form bounds come first: one robot's propellant range along the real centreline
    (rocket equation over the hop profile), the relay chain (eq. 7 along the centreline) and
    the data volume against the radio's bit rate. Options they rule out are not simulated.
    """
    from caveswarm.config import Scenario
    from caveswarm.missions.plan import feasibility, smallest_team
    from caveswarm.sim.world import build_cave

    n_max = _whole(max_robots, "--max-robots", 3, 10_000)
    n_workers = _whole(workers, "--workers", 1, 64)
    modes = _mobilities(mobility)
    path = Path(scenario)
    if (path.suffix and not path.exists()) or path.is_dir():
        raise ConfigError(
            "scenario", scenario, "no such scenario file (a .toml path, or a name in scenarios/)"
        )
    sc = Scenario.load(path).with_overrides(parse_sets(sets))
    loads = _loads(propellant_kg, sc)
    cave = build_cave(sc)
    if check_only:
        for mode in modes or [sc.team.mobility]:
            click.echo(_check_line(feasibility(sc, cave, mode)))
        return
    result = smallest_team(sc, max_robots=n_max, mobilities=modes, propellant_kgs=loads,
                           workers=n_workers, progress=not quiet, cave=cave)  # fmt: skip
    for check in result.checks:
        click.echo(_check_line(check))
    if result.trials:
        click.echo("missions simulated (robots: outcome, delivered, map time):")
        for t in sorted(result.trials, key=lambda t: (t.mobility, t.propellant_kg, t.n_robots)):
            what = t.error or f"{t.outcome}, {t.delivered_fraction:.1%}, {_hms(t.map_time_s)}"
            click.echo(f"  {t.mobility}, {t.propellant_kg:g} kg, {t.n_robots} robots: {what}")
    b = result.best
    if b is not None:
        click.echo(f"smallest team: {b.n_robots} robots ({b.mobility}, {b.propellant_kg:g} kg "
                   f"of propellant each), map time {_hms(b.map_time_s)} "
                   f"({b.map_time_s / 3600:.2f} h)")  # fmt: skip
    else:
        click.echo(f"no team of up to {result.max_robots} robots meets the goal: {result.reason}")
    sys.stdout.flush()


def _check_line(c) -> str:
    head = (f"{c.mobility}, {c.propellant_kg:g} kg: goal needs {c.need_m / 1000:.2f} km, one "
            f"robot reaches {c.reach_m / 1000:.2f} km; relay chain {c.chain_robots} robots; "
            f"{c.data_bytes / 1e9:.2f} GB in {c.transfer_s / 3600:.1f} h at "
            f"{c.rate_bps / 1e6:g} Mbit/s")  # fmt: skip
    verdict = "within reach" if c.within_reach else "out of reach: " + "; ".join(c.reasons)
    return f"{head} -> {verdict}"
