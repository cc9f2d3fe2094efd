"""The mission replayed (`sim.replay`): the replay accounts for every second the World does and
ends where the World ends; the World's face times agree with its own delivery accounting and
with the radio's chunk stamps; arcs land where logged; replayed links are the World's."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.missions import make_policy
from caveswarm.sim import replay as rp
from caveswarm.sim.events import EventLog
from caveswarm.sim.run import run_world
from caveswarm.sim.world import ACTIVITIES, STATUS_NAMES, World

SHORT = {
    "cave.length_m": 120,
    "team.n_robots": 6,
    "mission.resolution_mm2_per_px": 50,
    "mission.policy": "bucket_brigade",
    "mission.policy_params.stops": "paper",
}


def _run(extra: dict | None = None) -> World:
    sc = Scenario.load("paper_250m").with_overrides({**SHORT, **(extra or {})})
    world = World(sc)
    run_world(world, make_policy(sc.mission.policy, sc.mission.policy_params))
    return world


@pytest.fixture(scope="module")
def plain():
    return _run()


@pytest.fixture(scope="module")
def with_loss():
    # The explorer (the last mobile robot) fails in the middle of the mission; the team does
    # not finish the map without it, so the mission runs to its (shortened) time limit.
    return _run({"faults.losses": [{"t_s": 200.0, "robot": 3}], "mission.time_limit_s": 3600.0})


@pytest.mark.parametrize("which", ["plain", "with_loss"])
def test_replay_accounts_for_every_robot_second_like_the_world(which, request):
    world = request.getfixturevalue(which)
    got = rp.MissionReplay.from_world(world).time_in_s()
    assert sorted(got) == sorted(ACTIVITIES)
    for k, name in enumerate(ACTIVITIES):
        np.testing.assert_allclose(got[name], world.time_in_s[:, k], atol=1e-6, err_msg=name)
    if which == "with_loss":
        assert got["failed"][3] == pytest.approx(world.t - 200.0)


@pytest.mark.parametrize("which", ["plain", "with_loss"])
def test_replayed_positions_end_where_the_world_ends(which, request, tmp_path):
    world = request.getfixturevalue(which)
    world.log.save(tmp_path / "events.jsonl")
    saved = EventLog.load(tmp_path / "events.jsonl")
    replay = rp.MissionReplay.from_world(world, saved)
    np.testing.assert_allclose(replay.positions_at(world.t), world.pos, atol=1e-9)
    assert list(replay.status_at(world.t)) == [STATUS_NAMES[s] for s in world.status]
    # from_world is from_log with the World's travel legs and radius
    direct = rp.MissionReplay.from_log(
        saved, world.cave, world.n, world.t, world.options.travel_hop_m, world.robot.radius_m
    )
    assert direct.intervals == replay.intervals
    assert replay.outcome == world.outcome


def _times_from_chunks(world: World, sizes: dict, faces: dict) -> np.ndarray:
    """Brute force: each message's completion from the radio's delivered chunks in time order,
    and per face the earliest completed message that carried it at the target."""
    rows = world.transport.delivered()
    got, done = {}, {}
    for j in np.argsort(rows["delivered_s"], kind="stable"):
        mid = int(rows["msg_id"][j])
        got[mid] = got.get(mid, 0) + int(rows["bytes"][j])
        if mid in sizes and mid not in done and got[mid] >= sizes[mid]:
            done[mid] = float(rows["delivered_s"][j])
    out = np.full(world.coverage.n_faces, np.inf)
    for mid, t in done.items():
        f, v = faces[mid]
        for face in f[v <= world.res_target]:
            out[face] = min(out[face], t)
    return out


def test_face_times_are_the_worlds_accounting_and_the_radios_stamps():
    sc = Scenario.load("paper_250m").with_overrides(SHORT)
    world = World(sc)
    sizes, faces, imaged_ref = {}, {}, np.full(world.coverage.n_faces, np.inf)

    def keep(w):  # what each image message held, before the World forgets it
        for mid, (nb, f, v) in w.messages.items():
            sizes.setdefault(mid, nb)
            faces.setdefault(mid, (f, v))
        first = (w.coverage.best_res_mm2_per_px <= w.res_target) & ~np.isfinite(imaged_ref)
        imaged_ref[first] = w.t

    run_world(world, make_policy(sc.mission.policy, sc.mission.policy_params), progress=keep)
    times = rp.FaceTimes.from_world(world)
    assert times.exact
    np.testing.assert_array_equal(times.imaged_t_s, imaged_ref)
    np.testing.assert_array_equal(times.delivered_t_s, _times_from_chunks(world, sizes, faces))
    np.testing.assert_array_equal(
        np.isfinite(times.delivered_t_s), world.delivered_res <= world.res_target
    )
    np.testing.assert_array_equal(
        np.isfinite(times.imaged_t_s), world.coverage.best_res_mm2_per_px <= world.res_target
    )
    assert (times.delivered_t_s >= times.imaged_t_s).all()
    t, imaged, delivered = rp.coverage_curve(times, world.coverage.area_m2, world.target_mask)
    assert delivered[-1] == pytest.approx(world.delivered_fraction, abs=1e-9)
    assert t[-1] <= world.last_delivery_s + 1e-9
    assert t[0] == 0.0 and imaged[0] == 0.0 and (np.diff(t) > 0).all()
    assert (np.diff(imaged) >= 0).all() and (np.diff(delivered) >= 0).all()


def test_ballistic_path_lands_on_time_at_the_logged_points():
    g = 3.711
    pts = np.array([[0.0, 0.0, 0.15], [12.0, 0.0, 0.15], [30.0, 1.0, 0.5]])
    path, times = rp.ballistic_path(pts, 10.0, 5.0, g)
    np.testing.assert_allclose(path[0], pts[0])
    np.testing.assert_allclose(path[-1], pts[-1], atol=1e-12)
    assert times[0] == 10.0 and times[-1] == pytest.approx(15.0)
    assert (np.diff(times) > 0).all()
    # First leg: a flat hop of flight time T rises g T^2 / 8.
    n = rp.ARC_SAMPLES
    leg = times <= times[n - 1] + 1e-12
    t1 = times[n - 1] - 10.0
    assert path[leg, 2].max() - 0.15 == pytest.approx(g * t1**2 / 8, rel=0.02)


def test_replayed_links_are_the_worlds_and_leave_it_untouched(plain):
    world = plain
    links = rp.replay_links(world)
    alive = np.concatenate([[True, True], world.radio_ok & (world.status != 2)])
    want = world.link_model(world.node_positions, world.cave, alive=alive).pairs
    np.testing.assert_array_equal(links(world.node_positions, alive), want)
    # A random link model draws from a copy of the World's radio stream.
    sc = Scenario.load("earth_analogue").with_overrides({"cave.length_m": 80})
    w = World(sc)
    state = w.rng["radio"].bit_generator.state
    nodes = w.node_positions
    rp.replay_links(w)(nodes, np.ones(len(nodes), bool))
    assert w.rng["radio"].bit_generator.state == state


def test_panorama_stops_are_where_the_robots_imaged(plain):
    world = plain
    replay = rp.MissionReplay.from_world(world)
    stops = rp.panorama_stops(world.log, replay)
    done = world.log.select(action="panorama", outcome="done")
    assert len(stops) == len(done) > 0
    assert [r for _, r in stops] == [e.robot for e in done]
