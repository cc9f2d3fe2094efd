"""`plan`: the closed-form bounds before any mission, the smallest team by simulation, and the
command's answers and one-line errors."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.missions.plan import (
    bisect_team,
    feasibility,
    propellant_reach,
    smallest_team,
    split_points,
)
from caveswarm.physics.hop_plan import plan_hops_analytic
from caveswarm.physics.mobility import MOBILITY
from caveswarm.physics.skylight import skylight_descent
from caveswarm.sim.world import build_cave

SMALL = {"cave.length_m": 60.0, "mission.resolution_mm2_per_px": 30.0, "team.n_robots": 4,
         "mission.time_limit_s": 2 * 3600.0}  # fmt: skip


def _tube(length_m: float, **more) -> Scenario:
    return Scenario.load("paper_250m").with_overrides({"cave.length_m": length_m, **more})


@pytest.fixture(scope="module")
def tube_400():
    s = _tube(400.0)
    return s, build_cave(s)


def test_reach_is_the_rocket_equation_over_the_travel_legs(tube_400):
    s, cave = tube_400
    s = s.with_overrides({"team.propellant_kg": 0.2})
    reach, far, limit = propellant_reach(s, cave, "propulsive")
    assert far == pytest.approx(400.0, abs=1.0)
    # By hand on the straight tube: the descent, then 30 m hops under the 3 m roof, each
    # costing m (1 - exp(-dv / ve)) of the mass left.
    from caveswarm.physics.body import G0_MPS2, SphereX

    robot, g = SphereX(propellant_kg=0.2), 3.711
    depth = float(cave.base0[2] - cave.base1[2])
    fuel = 0.2 - float(skylight_descent(depth, g, robot=robot)["propellant_kg"])
    z = float(cave.base1[2])
    a, b = np.array([[0.0, 0.0, z]]), np.array([[30.0, 0.0, z]])
    dv = float(plan_hops_analytic(a, b, g, robot=robot, ceiling_z=z - 0.15 + 3.0).dv_total_mps[0])
    legs = math.floor(
        G0_MPS2 * robot.isp_s / dv * math.log((robot.dry_mass_kg + fuel) / robot.dry_mass_kg)
    )
    assert legs * 30.0 < far and limit == "propellant"
    assert reach == pytest.approx(legs * 30.0, abs=30.0)  # to within one leg


def test_each_cheaper_landing_reaches_farther(tube_400):
    s, cave = tube_400
    s = s.with_overrides({"team.propellant_kg": 0.2})  # so that none reaches the far end
    r = [propellant_reach(s, cave, m)[0] for m in ("propulsive", "passive", "bounce")]
    assert r[0] < r[1] <= r[2] < 400.0


def test_out_of_reach_says_how_far_and_simulates_nothing(tube_400):
    s, cave = tube_400
    low = s.with_overrides({"team.propellant_kg": 0.1})
    f = feasibility(low, cave)
    assert not f.within_reach and f.reach_m < f.need_m
    assert f"reaches {f.reach_m / 1000:.2f} km" in f.reasons[0]
    assert f.chain_robots == 16  # eq. 7 on 400 m at 30 m: ceil(400 / 30) + 2 (+1 at the end)
    res = smallest_team(low, cave=cave, max_robots=20)
    assert res.best is None and res.trials == []
    assert "one robot's propellant reaches" in res.reason


def test_data_volume_against_the_time_limit(tube_400):
    s, cave = tube_400
    f = feasibility(s, cave)
    assert f.transfer_s == pytest.approx(8 * f.data_bytes * 0.95 / 1e6)
    short = feasibility(s.with_overrides({"mission.time_limit_s": 60.0}), cave)
    assert any("Mbit/s takes" in r for r in short.reasons)


@pytest.mark.slow
def test_smallest_team_is_the_smallest_that_met_the_goal():
    s = _tube(60.0, **SMALL)
    res = smallest_team(s, max_robots=6, workers=2)
    assert res.best is not None and res.best.met
    met = {t.n_robots for t in res.trials if t.met}
    failed = {t.n_robots for t in res.trials if not t.met}
    assert res.best.n_robots == min(met)
    # Its neighbour below was simulated and failed (or it is the smallest team there is).
    assert res.best.n_robots == 3 or res.best.n_robots - 1 in failed
    # One mission a round instead of two: the same answer, and every team size both searches
    # simulated gave the same mission (deterministic in any worker process).
    again = smallest_team(s, max_robots=6, workers=1)
    assert (again.best.n_robots, again.best.map_time_s) == (res.best.n_robots, res.best.map_time_s)
    first = {t.n_robots: (t.outcome, t.delivered_fraction, t.map_time_s) for t in res.trials}
    for t in again.trials:
        if t.n_robots in first:
            assert first[t.n_robots] == (t.outcome, t.delivered_fraction, t.map_time_s)


class Oracle:
    """Stands in for the simulated missions of a search: which team sizes meet the goal. Keeps
    every round it was asked, to check what the search simulated."""

    def __init__(self, met):
        self.met, self.rounds = met, []

    def __call__(self, sizes):
        self.rounds.append(list(sizes))
        return {n: bool(self.met(n)) for n in sizes}

    @property
    def tried(self):
        return [n for r in self.rounds for n in r]


def _check_search(oracle, answer, lo, own, hi, k):
    tried = oracle.tried
    assert len(tried) == len(set(tried)), "a team size simulated twice"
    assert all(lo <= n <= hi for n in tried) and all(1 <= len(r) <= k for r in oracle.rounds)
    met = [n for n in tried if oracle.met(n)]
    if answer is None:
        assert not met and hi in tried
    else:
        assert answer == min(met)  # the smallest of those it simulated that met the goal
        assert answer == lo or (answer - 1 in tried and not oracle.met(answer - 1))


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("lo, own, hi", [(3, 36, 72), (3, 3, 3), (3, 10, 10), (5, 5, 40),
                                         (5, 20, 21), (3, 12, 100)])  # fmt: skip
def test_search_finds_the_smallest_team_of_a_monotone_goal(lo, own, hi, k):
    for need in range(lo - 1, hi + 2):  # the smallest team that meets the goal (hi + 1: none)
        oracle = Oracle(lambda n, need=need: n >= need)
        answer = bisect_team(oracle, lo, own, hi, k)
        assert answer == (None if need > hi else max(need, lo)), (need, oracle.rounds)
        _check_search(oracle, answer, lo, own, hi, k)
        if need <= own:  # the presumed own team holds: a (k + 1)-ary search below it
            assert len(oracle.rounds) <= math.ceil(math.log(own - lo + 2, k + 1)) + 1
            assert hi not in oracle.tried or hi == own


def test_search_on_the_paper_1km_bracket_takes_three_rounds_of_two():
    # paper_1km: 36 robots of its own (eq. 7), bound 72; 25 is the smallest that meets it.
    oracle = Oracle(lambda n: n >= 25)
    assert bisect_team(oracle, 3, 36, 72, 2) == 25
    assert oracle.rounds == [[13, 24], [28, 32], [25, 26]]  # neither 36 nor 72 simulated


def test_search_goes_above_the_own_team_when_it_fails():
    oracle = Oracle(lambda n: n >= 50)
    assert bisect_team(oracle, 3, 36, 72, 2) == 50
    assert oracle.rounds[:3] == [[13, 24], [28, 32], [33, 34]]
    assert oracle.rounds[3] == [35, 36]  # the own team beside the last size below it
    assert oracle.rounds[4] == [54, 72]  # then the bound, and a probe between
    oracle = Oracle(lambda n: False)
    assert bisect_team(oracle, 3, 36, 72, 2) is None
    assert oracle.tried[-1] == 72 or 72 in oracle.rounds[-1]


def test_search_answers_the_smallest_tried_even_when_more_is_not_always_better():
    rng = np.random.default_rng(16)
    for _ in range(200):
        lo, hi = 3, int(rng.integers(3, 60))
        own = int(rng.integers(lo, hi + 1))
        table = rng.random(hi + 1) < 0.5
        oracle = Oracle(lambda n, table=table: table[n])
        answer = bisect_team(oracle, lo, own, hi, int(rng.integers(1, 4)))
        _check_search(oracle, answer, lo, own, hi, 3)


def test_split_points_cut_the_bracket_evenly():
    assert split_points(2, 36, 2) == [13, 24]
    assert split_points(24, 36, 2) == [28, 32]
    assert split_points(24, 28, 2) == [25, 26]
    assert split_points(24, 26, 2) == [25]
    assert split_points(24, 25, 2) == []
    assert split_points(2, 36, 1) == [19]


def run(*args):
    return subprocess.run([sys.executable, "-m", "caveswarm", "plan", *args],
                          capture_output=True, text=True)  # fmt: skip


@pytest.mark.parametrize("args, needle", [
    (["--max-robots", "2"], "--max-robots"),
    (["--max-robots", "many"], "--max-robots"),
    (["--workers", "0"], "--workers"),
    (["--mobility", "fly"], "--mobility"),
    (["--propellant-kg", "0.9"], "--propellant-kg"),
    (["--set", "team.mobility=fly"], "team.mobility"),
])  # fmt: skip
def test_bad_flags_are_one_line_and_exit_2(args, needle):
    out = run("scenarios/paper_250m.toml", "--check-only", *args)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and needle in out.stderr
    assert out.stdout == ""


def test_plan_answers_with_a_team_or_a_reason():
    out = run("scenarios/paper_250m.toml", "--quiet", "--max-robots", "5",
              *[f"--set={k}={v}" for k, v in SMALL.items()])  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "within reach" in out.stdout
    assert "smallest team:" in out.stdout and "map time" in out.stdout
    out = run("scenarios/paper_250m.toml", "--quiet", "--set", "team.propellant_kg=0.05")
    assert out.returncode == 0, out.stderr
    assert "no team of up to" in out.stdout and "one robot's propellant reaches" in out.stdout


def test_every_mobility_mode_can_be_planned():
    out = run("scenarios/paper_250m.toml", "--check-only", "--mobility", "all")
    assert out.returncode == 0, out.stderr
    for name in MOBILITY:
        assert f"{name}, 0.5 kg" in out.stdout


@pytest.mark.slow
def test_when_the_largest_team_fails_the_reason_says_what_it_achieved():
    s = _tube(60.0, **{**SMALL, "team.n_robots": 3, "mission.coverage_fraction": 1.0})
    res = smallest_team(s, max_robots=3, workers=1)
    assert res.best is None and len(res.trials) == 1
    t = res.trials[0]
    assert not t.met and t.n_robots == 3
    assert f"even 3 robots fall short of the 100% goal ({t.outcome}" in res.reason


def test_team_bounds_are_checked(tube_400):
    s, cave = tube_400
    from caveswarm.errors import ConfigError

    with pytest.raises(ConfigError, match="min_robots"):
        smallest_team(s, cave=cave, max_robots=5, min_robots=6)
    with pytest.raises(ConfigError, match="max_robots"):
        smallest_team(s, cave=cave, max_robots=2)
