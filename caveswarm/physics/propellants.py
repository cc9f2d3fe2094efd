"""Propellant catalogue of the paper's Tables 2 (solid) and 3 (liquid), as package data."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cache
from importlib import resources

from caveswarm.errors import ConfigError

#: The paper's proposal (kerosene / RP-1 with hydrogen peroxide).
DEFAULT_PROPELLANT = "kerosene/H2O2"


@dataclass(frozen=True)
class Propellant:
    """One row of Table 2 or 3. ``paper_flight_time_s`` is the paper's column, kept for
    comparison only: no single propellant load reproduces it (FACTS.md)."""

    name: str
    kind: str  # solid | bipropellant | monopropellant
    fuel: str
    oxidiser: str  # "" for solids and monopropellants
    molecular_weight_kg_per_kmol: float
    combustion_temp_k: float
    isp_s: float
    paper_flight_time_s: float
    source: str


@cache
def load_propellants() -> dict[str, Propellant]:
    """All catalogue rows keyed by name, in the paper's order."""
    text = resources.files("caveswarm").joinpath("data", "propellants.csv").read_text("utf-8")
    out: dict[str, Propellant] = {}
    for row in csv.DictReader(text.splitlines()):
        out[row["name"]] = Propellant(
            name=row["name"],
            kind=row["kind"],
            fuel=row["fuel"],
            oxidiser=row["oxidiser"],
            molecular_weight_kg_per_kmol=float(row["molecular_weight_kg_per_kmol"]),
            combustion_temp_k=float(row["combustion_temp_k"]),
            isp_s=float(row["isp_s"]),
            paper_flight_time_s=float(row["paper_flight_time_s"]),
            source=row["source"],
        )
    return out


def get_propellant(name: str) -> Propellant:
    """A catalogue entry by name (case-insensitive; "kerosene / H2O2" spacing tolerated)."""
    table = load_propellants()
    key = name.replace(" ", "").lower()
    for prop_name, prop in table.items():
        if prop_name.replace(" ", "").lower() == key:
            return prop
    raise ConfigError("robot.propellant", name, f"must be one of {list(table)}")
