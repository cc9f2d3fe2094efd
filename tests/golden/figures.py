"""The golden figures: headline outputs of the project, computed afresh, to compare with the
values stored in `golden.json` (tests/golden/test_golden.py) or to store them anew
(`python -m tests.golden.update`, after a change of results made on purpose).

Each group is a function returning {figure name: value}; names are "group/what/where". The
tolerance of every figure is stated in `TOLERANCES` with its reason (docs/reproducibility.md).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import math
import platform
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
STORE = Path(__file__).with_name("golden.json")

# Preset caves are measured at a shortened length: face sizes, sections and rubble density do
# not depend on it, and 200 m keeps each under a few seconds (kazumura's 65.5 km would not).
MESH_LENGTH_M = 200.0
# The simulated Table 4 cells (length m, resolution mm^2/px): the two cheapest, at both ends of
# the resolution axis (Table 4's 250 m column).
SIM_CELLS = ((250.0, 20.0), (250.0, 80.0))
MISSION_SCENARIO = "scenarios/paper_250m.toml"
ENV_VARIANT, ENV_SEED, ENV_STEPS = "straight_60m_5", 0, 60

# The packages whose versions are stored beside the figures (what they were measured with).
PACKAGES = (
    "numpy",
    "numba",
    "scipy",
    "trimesh",
    "embreex",
    "manifold3d",
    "shapely",
    "networkx",
    "pettingzoo",
    "gymnasium",
    "torch",
    "stable-baselines3",
    "supersuit",
    "torchrl",
)


@dataclass(frozen=True)
class Tolerance:
    """How far a figure may move before it counts as changed: |new - old| <= abs + rel |old|."""

    rel: float
    abs: float
    why: str

    def holds(self, old: object, new: object) -> bool:
        if isinstance(old, str) or isinstance(new, str):
            return old == new
        if not (isinstance(old, int | float) and isinstance(new, int | float)):
            return False
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        return abs(new - old) <= self.abs + self.rel * abs(old)


EXACT = Tolerance(0.0, 0.0, "a count or a digest: any change is a changed result")
# Same inputs and versions give bit-identical results (the project's determinism guarantee),
# so only last-digit noise is allowed: a sum of 1e5 float64 terms in another order moves by
# about 1e-11 relative. Anything larger is a changed result, to be looked at, not absorbed.
ROUNDING = Tolerance(
    1e-9,
    1e-12,
    "float64 rounding only (a reordered sum of 1e5 terms moves ~1e-11 relative); the results "
    "are deterministic, so anything more is a changed result",
)

# Figure name prefix -> tolerance; the longest matching prefix wins.
TOLERANCES: dict[str, Tolerance] = {
    "mesh/": ROUNDING,
    "mesh/faces/": EXACT,
    "mesh/boulders/": EXACT,
    "table4/": ROUNDING,
    "table4/robots/": EXACT,
    "sim_table4/": ROUNDING,
    "sim_table4/panoramas/": EXACT,
    "sim_table4/robots/": EXACT,
    "mission/": ROUNDING,
    "mission/hops": EXACT,
    "mission/panoramas": EXACT,
    "mission/bytes_": EXACT,
    "mission/outcome": EXACT,
    "env/": EXACT,
    "env/total_reward": ROUNDING,
    "env/t_end_s": ROUNDING,
}


def tolerance(name: str) -> Tolerance:
    """The tolerance of a figure (its longest matching prefix in `TOLERANCES`)."""
    best = max((p for p in TOLERANCES if name.startswith(p)), key=len, default=None)
    if best is None:
        raise KeyError(f"golden figure {name!r} has no tolerance in TOLERANCES")
    return TOLERANCES[best]


# --- the caves, built once per process -----------------------------------------------------
@functools.cache
def _cave(name: str, length_m: float):
    from caveswarm.cave import generate, preset

    return generate(preset(name, length_m=length_m), 0)


# --- the groups ------------------------------------------------------------------------------
def mesh_figures() -> dict[str, object]:
    """Faces, volume and wall area of every preset's cave (seed 0, `MESH_LENGTH_M`)."""
    from caveswarm.cave.spec import PRESETS

    out: dict[str, object] = {}
    for name in PRESETS:
        s = _cave(name, MESH_LENGTH_M).summary()
        out[f"mesh/faces/{name}"] = int(s["faces"])
        out[f"mesh/boulders/{name}"] = int(s["boulders"])
        out[f"mesh/volume_m3/{name}"] = float(s["volume_m3"])
        out[f"mesh/wall_area_m2/{name}"] = float(s["wall_area_m2"])
    return out


def table4_figures() -> dict[str, object]:
    """The 24 analytic Table 4 cells of each model (minutes) and eq. 7's robots per length."""
    from caveswarm.mapping.feasibility import PAPER_LENGTHS_M, PAPER_RES_MM2_PER_PX, table4

    tab = table4(PAPER_LENGTHS_M, PAPER_RES_MM2_PER_PX, models=("paper_fit", "eq9_literal"))
    out: dict[str, object] = {}
    for j, d in enumerate(tab.lengths_m):
        out[f"table4/robots/{d:g}m"] = int(tab.robots[j])
    for m in tab.models:
        for i, r in enumerate(tab.res_mm2_per_px):
            for j, d in enumerate(tab.lengths_m):
                out[f"table4/{m.name}/{r:g}mm2_{d:g}m"] = float(tab.map_time_min[m.name][i, j])
    return out


def sim_table4_figures() -> dict[str, object]:
    """Simulated Table 4 cells (`caveswarm table4 --simulate`): map time, robots, panoramas,
    delivered fraction."""
    from caveswarm.missions.table4 import run_cell

    out: dict[str, object] = {}
    for d, r in SIM_CELLS:
        m = run_cell((d, r, 0, "paper"))
        cell = f"{r:g}mm2_{d:g}m"
        out[f"sim_table4/map_time_min/{cell}"] = float(m["map_time_min"])
        out[f"sim_table4/robots/{cell}"] = int(m["robots"])
        out[f"sim_table4/panoramas/{cell}"] = int(m["panoramas"])
        out[f"sim_table4/delivered_fraction/{cell}"] = float(m["delivered_fraction"])
    return out


def mission_figures() -> dict[str, object]:
    """The summary of the shipped paper_250m mission (its own policy and seed)."""
    from caveswarm.config import Scenario
    from caveswarm.missions import run_mission

    m = run_mission(Scenario.load(ROOT / MISSION_SCENARIO))
    keys = ("outcome", "delivered_fraction", "time_s", "map_time_s", "hops", "panoramas",
            "bytes_generated", "bytes_delivered", "fuel_used_kg")  # fmt: skip
    return {f"mission/{k}": m[k] for k in keys}


def env_figures() -> dict[str, object]:
    """A fixed rollout of the env (random valid actions from a seeded generator): the digest of
    every observation, reward, termination and truncation, and two readable totals."""
    from caveswarm.env import parallel_env

    penv = parallel_env(ENV_VARIANT)
    obs, infos = penv.reset(seed=ENV_SEED)
    rng = np.random.default_rng(ENV_SEED)
    h = hashlib.sha256()
    total = 0.0
    steps = 0
    for _ in range(ENV_STEPS):
        if not penv.agents:
            break
        acts = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"]))) for a in penv.agents}
        obs, rew, term, trunc, infos = penv.step(acts)
        for a in sorted(obs):
            h.update(a.encode())
            h.update(np.ascontiguousarray(obs[a]).tobytes())
            h.update(np.float64(rew[a]).tobytes())
            h.update(bytes([bool(term[a]), bool(trunc[a])]))
        total += float(sum(rew.values()))
        steps += 1
    return {
        "env/digest": h.hexdigest(),
        "env/steps": steps,
        "env/total_reward": total,
        "env/t_end_s": float(penv.world.t),
    }


GROUPS: dict[str, Callable[[], dict[str, object]]] = {
    "mesh": mesh_figures,
    "table4": table4_figures,
    "sim_table4": sim_table4_figures,
    "mission": mission_figures,
    "env": env_figures,
}


def versions() -> dict[str, str]:
    """Python and the versions of `PACKAGES` installed here."""
    out = {
        "python": platform.python_version(),
        "platform": f"{platform.system()}-{platform.machine()}",
    }
    for p in PACKAGES:
        try:
            out[p] = importlib.metadata.version(p)
        except importlib.metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def compare(group: str, stored: dict[str, object], new: dict[str, object]) -> list[str]:
    """One line per figure of `group` that moved beyond its tolerance (or appeared, or went)."""
    lines = []
    for name in sorted(set(stored) | set(new)):
        if not name.startswith(f"{group}/"):
            continue
        if name not in new:
            lines.append(f"{name}: stored {stored[name]!r}, no longer computed")
        elif name not in stored:
            lines.append(f"{name}: new figure {new[name]!r}, not stored")
        elif not tolerance(name).holds(stored[name], new[name]):
            tol = tolerance(name)
            lines.append(
                f"{name}: stored {stored[name]!r}, now {new[name]!r} "
                f"(tolerance rel {tol.rel:g}, abs {tol.abs:g}: {tol.why})"
            )
    return lines
