"""Feasibility before the mission, then the smallest team that meets the goal, by simulation.

`feasibility(scenario)` answers in closed form (no mission simulated) whether the goal is within
reach, from three bounds that no team policy can beat:

- **Propellant range of one robot.** Robots cannot refuel, so every wall to be mapped must lie
  within one robot's range of the foot of the shaft. The range is the rocket equation over the
  hop profile the robots travel with: the skylight descent, then the route's legs along the real
  centreline (`sim.routes.route`, legs of at most `WorldOptions.travel_hop_m`), each planned on
  the mesh by the scenario's mobility mode (`physics.mobility`), the mass falling leg by leg
  (m' = m exp(-dv / (Isp g0))). It is an upper bound: mapping stops and the mid-course
  corrections of real flights cost more.
- **The relay chain**: eq. 7 along the real centreline (`radio.relays.plan_relays`): the robots a
  chain needs to keep every passage in radio reach of Base 0 all the time. Teams smaller than
  this can still succeed by carrying data back into reach, so it is reported, not enforced.
- **Data volume against the chain's bandwidth**: one panorama (`SphereXRig.panorama_bytes`)
  every 2 R along every passage (R the camera range at the goal resolution, eq. 6: the paper's
  stops), all of it through the one link into Base 0 at the radio's bit rate. The transfer time
  must fit in the mission's time limit.

`smallest_team(scenario, ...)` then searches team sizes by simulation with the scenario's own
policy (whatever `mission.policy` names in the registry), optionally over propellant loads and
mobility modes, by a (workers + 1)-ary search (`bisect_team`): the scenario's own team is
presumed to meet the goal, and each round simulates `workers` team sizes between the largest
team known to fail and the smallest known (or presumed) to succeed, in parallel on a process
pool (`sweep.runner.run_local`), until the two are neighbours. The own team and the upper bound
are simulated only when every smaller team tried fails. The search assumes a larger team never
does worse; every mission it ran is in the result, so a reader can see where that did not hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.mapping.camera import SphereXRig
from caveswarm.physics.body import G0_MPS2, MassBudget, SphereX, gravity_mps2
from caveswarm.physics.hop_plan import plan_hops_analytic, rest_position
from caveswarm.physics.mobility import get_mobility
from caveswarm.physics.skylight import skylight_descent
from caveswarm.radio.links import DEFAULT_RATE_BPS
from caveswarm.radio.relays import plan_relays
from caveswarm.sim.routes import resting_point, route
from caveswarm.sim.world import WorldOptions, build_cave, team_size

#: Metrics each simulated mission of the search returns.
TRIAL_METRICS = ["outcome", "delivered_fraction", "map_time_s", "time_s", "fuel_used_kg",
                 "robots_short_of_fuel", "failed", "panoramas"]  # fmt: skip
_TRIAL_TARGET = "caveswarm.missions.plan:trial"


@dataclass(frozen=True)
class Feasibility:
    """Closed-form bounds of one scenario (see the module doc). Lengths m, times s.

    ``need_m``: how far from the foot of the shaft the team must image for the goal (the goal's
    fraction of all passage length, nearest first, less one camera range); ``far_end_m``: the
    farthest passage end; ``reach_m``: one robot's propellant range along the route to it
    (``reach_limit``: what stopped it). ``chain_robots``: eq. 7 along the real centreline.
    ``data_bytes`` / ``rate_bps`` / ``transfer_s``: the data volume and its time through the
    link into Base 0. ``reasons``: why the goal is out of reach (empty: within reach)."""

    mobility: str
    propellant: str
    propellant_kg: float
    need_m: float
    far_end_m: float
    reach_m: float
    reach_limit: str
    chain_robots: int
    data_bytes: float
    rate_bps: float
    transfer_s: float
    time_limit_s: float
    reasons: tuple[str, ...] = ()

    @property
    def within_reach(self) -> bool:
        return not self.reasons


@dataclass(frozen=True)
class Trial:
    """One simulated mission of the search."""

    n_robots: int
    mobility: str
    propellant_kg: float
    outcome: str
    delivered_fraction: float
    map_time_s: float
    fuel_used_kg: float
    met: bool
    error: str = ""


@dataclass
class PlanResult:
    """What `smallest_team` found. ``best``: the smallest team that met the goal (ties: the
    shorter map time), over every option searched; None if none did up to ``max_robots``.
    ``checks``: the closed-form bounds of each option; ``trials``: every mission simulated;
    ``reason``: why no team exists, in plain words (empty when one does)."""

    scenario: str
    goal_fraction: float
    max_robots: int
    checks: list[Feasibility] = field(default_factory=list)
    trials: list[Trial] = field(default_factory=list)
    best: Trial | None = None
    reason: str = ""


# ----------------------------------------------------------------------------- closed form


def _robot(scenario: Scenario) -> SphereX:
    team = scenario.team
    try:
        return SphereX(budget=MassBudget(**team.budget), propellant=team.propellant,
                       propellant_kg=team.propellant_kg, **team.robot)  # fmt: skip
    except TypeError as exc:
        raise ConfigError("team.robot", sorted(team.robot), f"unknown field ({exc})") from None


def _distance_from_foot(cave) -> list[np.ndarray]:
    """Per passage, the distance (m) along the passages from the foot of the shaft to each of
    its centreline stations (through the junctions of branches)."""
    foot_station = float(cave.locate(cave.base1[None])[0][0])
    out: list[np.ndarray] = []
    for p in cave.passages:
        if p.parent is None:
            out.append(np.abs(p.station_m - foot_station))
        else:
            parent = cave.passages[p.parent]
            at = float(np.interp(p.junction_station_m, parent.station_m, out[p.parent]))
            out.append(at + (p.station_m - p.station_m[0]))
    return out


def _need_m(dist: list[np.ndarray], goal: float, camera_m: float) -> float:
    """Distance from the foot within which ``goal`` of all passage length lies, less a camera
    range (walls as long as the passage they line: area proportional to length)."""
    d = np.concatenate(dist)
    w = np.concatenate([np.gradient(p) if len(p) > 1 else np.ones(1) for p in dist])
    order = np.argsort(d)
    cum = np.cumsum(np.abs(w[order]))
    k = int(np.searchsorted(cum, goal * cum[-1] - 1e-9))
    return max(float(d[order][min(k, len(d) - 1)]) - camera_m, 0.0)


def propellant_reach(
    scenario: Scenario, cave=None, mobility: str | None = None, options: WorldOptions | None = None
) -> tuple[float, float, str]:
    """One robot's range from the foot of the shaft towards the farthest passage end: (reach m,
    far end m, what stopped it). The rocket equation over the descent and the route's legs,
    each planned on the mesh by the mobility mode; see the module doc."""
    cave = cave if cave is not None else build_cave(scenario)
    options = options or WorldOptions()
    robot = _robot(scenario)
    mob = get_mobility(mobility or scenario.team.mobility)
    g = gravity_mps2(cave.spec.body)
    dist = _distance_from_foot(cave)
    far = max(range(len(dist)), key=lambda p: float(dist[p][-1]))
    far_m = float(dist[far][-1])
    end = resting_point(
        cave, far, float(cave.passages[far].station_m[-1]) - 1.0, 0.0, robot.radius_m
    )
    foot = rest_position(cave, cave.base1[None, :2], robot.radius_m)[0]
    legs = route(cave, foot, end, options.travel_hop_m, robot.radius_m)
    fuel = float(robot.propellant_kg)
    depth = float(cave.base0[2] - cave.base1[2])
    descent = skylight_descent(depth, g, fuel_kg=fuel, robot=robot, mode=options.descent_mode)
    if not bool(descent["feasible"]):
        return 0.0, far_m, "the skylight descent alone takes more propellant than a robot holds"
    fuel -= float(descent["propellant_kg"])
    if len(legs) == 0:
        return far_m, far_m, "none"
    starts = np.vstack([foot[None], legs[:-1]])
    plan = mob.plan(
        cave,
        starts,
        legs,
        fuel_kg=np.full(len(legs), robot.propellant_kg),
        robot=robot,
        g=g,
        config=mob.hop_config,
    )
    dv_leg = plan.dv_total_mps.copy()
    odd = ~np.isfinite(dv_leg)  # legs the mesh planner refuses where the route put them (a
    if odd.any():  # boulder on the spot): a robot goes round; charge the flat-ceiling arc
        roof = np.minimum(cave.ceiling_z(starts[odd, :2]), cave.ceiling_z(legs[odd, :2]))
        flat = plan_hops_analytic(
            starts[odd], legs[odd], g, robot=robot, ceiling_z=roof, config=mob.hop_config
        )
        dv_leg[odd] = flat.dv_total_mps
    (station, _, passage) = cave.locate(legs)
    along = _along(dist, cave, station, passage)
    ve = robot.isp_s * G0_MPS2
    reach, limit = 0.0, "none"
    for j in range(len(legs)):
        dv = float(dv_leg[j])
        if not math.isfinite(dv):
            limit = f"a leg at {along[j]:.0f} m cannot be flown ({plan.reason_names()[j].lower()})"
            break
        spent = (robot.dry_mass_kg + fuel) * -math.expm1(-dv / ve)
        if spent > fuel + 1e-12:
            limit = "propellant"
            break
        fuel -= spent
        reach = max(reach, float(along[j]))
    else:
        reach = far_m
    return reach, far_m, limit


def _along(dist: list[np.ndarray], cave, station: np.ndarray, passage: np.ndarray) -> np.ndarray:
    return np.array([float(np.interp(s, cave.passages[int(p)].station_m, dist[int(p)]))
                     for s, p in zip(station, passage, strict=True)])  # fmt: skip


def _rate_bps(scenario: Scenario) -> float:
    params = scenario.radio.params
    key = "rate_bps" if scenario.radio.model == "disk_los" else "capacity_bps"
    return float(params.get(key, DEFAULT_RATE_BPS))


def feasibility(scenario: Scenario, cave=None, mobility: str | None = None) -> Feasibility:
    """The closed-form bounds of `scenario` (with ``mobility`` instead of its own, if given)."""
    cave = cave if cave is not None else build_cave(scenario)
    mobility = mobility or scenario.team.mobility
    get_mobility(mobility)
    mission = scenario.mission
    rig = SphereXRig(compression_ratio=scenario.camera.compression)
    camera_m = float(rig.camera.range_m(mission.resolution_mm2_per_px))
    dist = _distance_from_foot(cave)
    need = _need_m(dist, mission.coverage_fraction, camera_m)
    reach, far_m, limit = propellant_reach(scenario, cave, mobility)
    chain = plan_relays(cave, range_m=scenario.radio.range_m).n_robots
    total_m = float(sum(p.length_m for p in cave.passages))
    stops = math.ceil(total_m / (2.0 * camera_m))
    data = stops * rig.panorama_bytes()
    rate = _rate_bps(scenario)
    transfer = 8.0 * data * mission.coverage_fraction / rate
    reasons = []
    if reach + 1e-9 < need:
        why = "" if limit == "propellant" else f" ({limit})"
        reasons.append(
            f"the goal needs walls {need / 1000:.2f} km from the skylight ({far_m / 1000:.2f} km "
            f"to the far end); one robot's propellant reaches {reach / 1000:.2f} km{why}"
        )
    if transfer > mission.time_limit_s:
        reasons.append(
            f"{data * mission.coverage_fraction / 1e9:.2f} GB to bring home at "
            f"{rate / 1e6:g} Mbit/s takes {transfer / 3600:.1f} h, over the "
            f"{mission.time_limit_s / 3600:.1f} h limit"
        )
    return Feasibility(mobility, scenario.team.propellant, scenario.team.propellant_kg, need,
                       far_m, reach, limit, chain, data, rate, transfer, mission.time_limit_s,
                       tuple(reasons))  # fmt: skip


# ----------------------------------------------------------------------------- search


def trial(scenario: Scenario) -> dict[str, Any]:
    """One mission of the search (run in a worker process): `run_mission`'s metrics."""
    from caveswarm.missions import run_mission

    return run_mission(scenario)


def _variant(scenario: Scenario, mobility: str, propellant_kg: float) -> Scenario:
    return scenario.with_overrides({"team.mobility": mobility,
                                    "team.propellant_kg": propellant_kg})  # fmt: skip


def smallest_team(
    scenario: Scenario,
    max_robots: int | None = None,
    mobilities: Sequence[str] | None = None,
    propellant_kgs: Sequence[float] | None = None,
    workers: int = 2,
    progress: bool | Callable[[Trial], None] = False,
    cave=None,
    min_robots: int = 3,
) -> PlanResult:
    """The smallest team (robots, bases included) that meets the scenario's goal, by simulation.

    Options searched: every mobility mode in ``mobilities`` (default: the scenario's) with every
    propellant load in ``propellant_kgs`` (default: the scenario's). Teams from 3 to
    ``max_robots`` (default: twice the relay chain eq. 7 needs along the real centreline, at least
    the scenario's own team). Options that the closed-form bounds rule out are not simulated.
    ``progress``: True for a tqdm bar, or a function called with each finished trial.
    ``min_robots``: teams below it are taken to fail without simulating them (a known lower
    bound, e.g. from an earlier search, saves rounds).
    """
    cave = cave if cave is not None else build_cave(scenario)
    mobilities = list(mobilities or [scenario.team.mobility])
    for m in mobilities:
        get_mobility(m)
    loads = [float(x) for x in (propellant_kgs or [scenario.team.propellant_kg])]
    variants = [(m, p, _variant(scenario, m, p)) for m in mobilities for p in loads]
    checks = [feasibility(v, cave) for _, _, v in variants]
    chain = max(c.chain_robots for c in checks)
    own = team_size(scenario, cave)
    if max_robots is None:
        max_robots = max(2 * chain, own, 3)
    if not 3 <= max_robots <= 10_000:
        raise ConfigError("max_robots", max_robots, "must be a whole number in [3, 10000]")
    if not 3 <= min_robots <= max_robots:
        raise ConfigError("min_robots", min_robots, f"must be in [3, max_robots = {max_robots}]")
    result = PlanResult(scenario.name, scenario.mission.coverage_fraction, max_robots, checks)
    live = [(m, p, v, c) for (m, p, v), c in zip(variants, checks, strict=True)
            if c.within_reach]  # fmt: skip
    own = min(max(own, min_robots), max_robots)
    bar = _bar(progress, len(live), own - min_robots + 1, workers)
    try:
        best_of = [_search(v, m, p, own, min_robots, max_robots, workers, result, bar)
                   for m, p, v, _ in live]  # fmt: skip
    finally:
        if hasattr(bar, "close"):
            bar.total = bar.n  # the search often needs fewer missions than its bound
            bar.refresh()
            bar.close()
    found = [t for t in best_of if t is not None]
    if found:
        result.best = min(found, key=lambda t: (t.n_robots, t.map_time_s))
    else:
        result.reason = _why_none(result, live)
    return result


def _bar(progress, n_variants: int, width: int, workers: int):
    """A tqdm bar over the missions to simulate (a search's count per option, at most: its
    rounds over ``width`` team sizes, ``workers`` a round, and the upper end)."""
    if callable(progress) and not isinstance(progress, bool):
        return progress
    if not progress or n_variants == 0:
        return None
    from tqdm.auto import tqdm

    k = max(1, workers)
    per = k * math.ceil(math.log(max(width, 2), k + 1)) + 1
    return tqdm(total=n_variants * per, desc="missions", unit="mission", dynamic_ncols=True)


def _run(
    scenarios: list[tuple[int, Scenario]],
    mobility: str,
    propellant_kg: float,
    workers: int,
    result: PlanResult,
    bar,
) -> dict[int, Trial]:
    """Simulate the missions of one round in parallel; their trials by team size."""
    from caveswarm.sweep.runner import run_local

    tasks = [(_TRIAL_TARGET, str(n), s.model_dump(), TRIAL_METRICS) for n, s in scenarios]
    out: dict[int, Trial] = {}
    for res in run_local(tasks, max(1, min(workers, len(tasks)))):
        n = int(res["key"])
        m = res["metrics"]
        if res["status"] == "ok":
            t = Trial(n, mobility, propellant_kg, str(m["outcome"]),
                      float(m["delivered_fraction"]), float(m["map_time_s"]),
                      float(m["fuel_used_kg"]), m["outcome"] == "complete")  # fmt: skip
        else:
            first = (res["error"] or "failed").splitlines()[0]
            t = Trial(n, mobility, propellant_kg, "error", 0.0, math.nan, math.nan, False, first)
        out[n] = t
        result.trials.append(t)
        if callable(bar):
            bar(t)
        elif bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{n} robots: {t.outcome} {t.delivered_fraction:.0%}")
    return out


def _search(
    scenario: Scenario,
    mobility: str,
    propellant_kg: float,
    own: int,
    lo: int,
    hi: int,
    workers: int,
    result: PlanResult,
    bar,
) -> Trial | None:
    """The smallest team in [lo, hi] that meets the goal for one option, by `bisect_team`, each
    round's missions simulated in parallel."""

    def sized(ns: Iterable[int]) -> list[tuple[int, Scenario]]:
        return [(n, scenario.with_overrides({"team.n_robots": n})) for n in sorted(set(ns))]

    trials: dict[int, Trial] = {}

    def run_round(ns: list[int]) -> dict[int, bool]:
        got = _run(sized(ns), mobility, propellant_kg, workers, result, bar)
        trials.update(got)
        return {n: t.met for n, t in got.items()}

    n = bisect_team(run_round, lo, own, hi, max(1, workers))
    return None if n is None else trials[n]


def split_points(fail: int, top: int, k: int) -> list[int]:
    """``k`` team sizes strictly between ``fail`` and ``top`` that cut the interval into k + 1
    near-equal parts (fewer where it holds fewer whole numbers)."""
    gap = top - fail
    return sorted({fail + (i * gap) // (k + 1) for i in range(1, k + 1)} - {fail, top})


def bisect_team(
    run_round: Callable[[list[int]], dict[int, bool]], lo: int, own: int, hi: int, k: int = 2
) -> int | None:
    """The smallest team size in [lo, hi] for which ``run_round`` says the goal is met, assuming
    a larger team never does worse; None if not even ``hi`` meets it.

    ``run_round(sizes)`` simulates up to ``k`` sizes at once (one round) and says which met the
    goal. The scenario's own team ``own`` is presumed to meet it and is not simulated first: the
    rounds split (lo - 1, own) into k + 1 parts, k probes a round, the bracket shrinking to the
    part between the largest failure and the smallest success (a k + 1-ary search). ``own`` is
    simulated only once fewer than k sizes below it are left untried; if it fails, the search
    goes on above it with ``hi`` simulated in the next round, beside k - 1 probes between. The
    answer is always a size that was simulated and met the goal, whose next smaller size was
    simulated and failed (or is below ``lo``): the search stops when the bracket is tight.
    """
    if not lo <= own <= hi:
        raise ValueError(f"need lo <= own <= hi, got {lo}, {own}, {hi}")
    fail, ok = lo - 1, None  # largest size known to fail, smallest known to meet the goal
    presumed, tried = own, {}  # presumed: the upper end believed to meet it, not yet simulated
    while True:
        top = ok if ok is not None else presumed
        if ok is None and presumed in tried:  # the presumed upper end failed: the bound next
            if presumed == hi:
                return None
            presumed = top = hi
        if ok is not None and top - fail <= 1:
            return ok
        # Simulate the upper end itself in this round when it is not known to meet the goal and
        # either it is the bound or fewer than k sizes are left below it.
        confirm = ok is None and (presumed != own or top - fail - 1 < k)
        probes = split_points(fail, top, k - confirm) + ([top] if confirm else [])
        got = run_round(probes)
        tried.update(got)
        for n, met in got.items():
            if met:
                ok = n if ok is None else min(ok, n)
        below = [n for n, met in got.items() if not met and (ok is None or n < ok)]
        fail = max([fail, *below])


def _why_none(result: PlanResult, live) -> str:
    """Plain words for why no team up to the bound met the goal."""
    parts = []
    for c in result.checks:
        if c.reasons:
            parts.append(f"{c.mobility}, {c.propellant_kg:g} kg: " + "; ".join(c.reasons))
    for m, p, _, _ in live:
        mine = [t for t in result.trials if t.mobility == m and t.propellant_kg == p]
        top = max(mine, key=lambda t: t.n_robots, default=None)
        if top is not None:
            what = top.error or f"{top.outcome}, {top.delivered_fraction:.1%} delivered"
            parts.append(f"{m}, {p:g} kg: even {top.n_robots} robots fall short of the "
                         f"{result.goal_fraction:.0%} goal ({what})")  # fmt: skip
    return "; ".join(parts) or "no option to try"
