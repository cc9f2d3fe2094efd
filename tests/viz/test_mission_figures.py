"""Mission figures rebuilt from a World and its event log: the replay accounts for every second
the World does, delivery times agree with the World's own accounting, arcs land where logged."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from caveswarm.config import Scenario
from caveswarm.missions import make_policy
from caveswarm.sim.events import EventLog
from caveswarm.sim.run import run_world
from caveswarm.sim.world import ACTIVITIES, World
from caveswarm.viz import mission_figures as mf

SHORT = {
    "cave.length_m": 120,
    "team.n_robots": 6,
    "mission.resolution_mm2_per_px": 50,
    "mission.policy": "bucket_brigade",
    "mission.policy_params.stops": "paper",
}


def _run(extra: dict | None = None):
    sc = Scenario.load("paper_250m").with_overrides({**SHORT, **(extra or {})})
    world = World(sc)
    rec = mf.DeliveryRecorder(world)
    run_world(world, make_policy(sc.mission.policy, sc.mission.policy_params), progress=rec)
    return world, rec


@pytest.fixture(scope="module")
def plain():
    return _run()


@pytest.fixture(scope="module")
def with_loss():
    # The explorer (the last mobile robot) fails in the middle of the mission; the team does
    # not finish the map without it, so the mission runs to its (shortened) time limit.
    return _run({"faults.losses": [{"t_s": 200.0, "robot": 3}], "mission.time_limit_s": 3600.0})


def _replay(world, log=None):
    return mf.MissionReplay.from_log(
        log or world.log,
        world.cave,
        n_robots=world.n,
        t_end_s=world.t,
        radius_m=world.robot.radius_m,
    )


@pytest.mark.parametrize("which", ["plain", "with_loss"])
def test_replay_accounts_for_every_robot_second_like_the_world(which, request):
    world, _ = request.getfixturevalue(which)
    got = _replay(world).time_in_s()
    for k, name in enumerate(ACTIVITIES):
        np.testing.assert_allclose(got[name], world.time_in_s[:, k], atol=1e-6, err_msg=name)
    if which == "with_loss":
        assert got["failed"][3] == pytest.approx(world.t - 200.0)


@pytest.mark.parametrize("which", ["plain", "with_loss"])
def test_replayed_positions_end_where_the_world_ends(which, request, tmp_path):
    world, _ = request.getfixturevalue(which)
    world.log.save(tmp_path / "events.jsonl")
    replay = _replay(world, EventLog.load(tmp_path / "events.jsonl"))
    np.testing.assert_allclose(replay.positions_at(world.t), world.pos, atol=1e-9)
    from caveswarm.sim.world import STATUS_NAMES

    assert list(replay.status_at(world.t)) == [STATUS_NAMES[s] for s in world.status]


def test_recorded_delivery_times_reproduce_the_worlds_accounting(plain):
    world, rec = plain
    times = mf.FaceTimes.from_recorder(world, rec)
    assert times.exact
    np.testing.assert_array_equal(
        np.isfinite(times.delivered_t_s), world.delivered_res <= world.res_target
    )
    np.testing.assert_array_equal(
        np.isfinite(times.imaged_t_s), world.coverage.best_res_mm2_per_px <= world.res_target
    )
    assert (times.delivered_t_s >= times.imaged_t_s).all()
    t, imaged, delivered = mf.coverage_curve(times, world.coverage.area_m2, world.target_mask)
    assert delivered[-1] == pytest.approx(world.delivered_fraction, abs=1e-9)
    assert t[-1] <= world.last_delivery_s + 1e-9


def test_approximate_times_are_never_early(plain):
    world, rec = plain
    exact = mf.FaceTimes.from_recorder(world, rec)
    approx = mf.FaceTimes.approximate(world)
    assert not approx.exact
    fin = np.isfinite(exact.delivered_t_s)
    np.testing.assert_array_equal(np.isfinite(approx.delivered_t_s), fin)
    assert (approx.delivered_t_s[fin] >= exact.delivered_t_s[fin] - 1e-9).all()
    assert (approx.imaged_t_s[fin] >= exact.imaged_t_s[fin] - 1e-9).all()


def test_ballistic_path_lands_on_time_at_the_logged_points():
    g = 3.711
    pts = np.array([[0.0, 0.0, 0.15], [12.0, 0.0, 0.15], [30.0, 1.0, 0.5]])
    path, times = mf.ballistic_path(pts, 10.0, 5.0, g)
    np.testing.assert_allclose(path[0], pts[0])
    np.testing.assert_allclose(path[-1], pts[-1], atol=1e-12)
    assert times[0] == 10.0 and times[-1] == pytest.approx(15.0)
    assert (np.diff(times) > 0).all()
    # First leg: a flat hop of flight time T rises g T^2 / 8.
    leg = times <= times[mf._ARC_SAMPLES - 1] + 1e-12
    t1 = times[mf._ARC_SAMPLES - 1] - 10.0
    assert path[leg, 2].max() - 0.15 == pytest.approx(g * t1**2 / 8, rel=0.02)


def test_figures_and_animation_of_a_mission_with_a_failure(with_loss, tmp_path):
    world, rec = with_loss
    paths = mf.mission_figures(world, tmp_path, rec, max_frames=12)
    assert sorted(p.name for p in paths) == sorted([*mf.FIGURE_NAMES, "mission.gif"])
    with Image.open(tmp_path / "mission.gif") as im:
        assert im.n_frames == 12
    # Nothing but the outputs: the temporary files were renamed or removed.
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)
