"""Mission figures and the animation, drawn from a World, its replay and its face times."""

from __future__ import annotations

import pytest
from PIL import Image

from caveswarm.config import Scenario
from caveswarm.missions import make_policy
from caveswarm.sim.replay import FaceTimes, MissionReplay
from caveswarm.sim.run import run_world
from caveswarm.sim.world import World
from caveswarm.viz import mission_figures as mf
from caveswarm.viz.mission_animation import animate
from tests.sim.test_replay import SHORT  # the short mission the replay is tested on


@pytest.fixture(scope="module")
def with_loss():
    # The explorer (the last mobile robot) fails in the middle of the mission; the team does
    # not finish the map without it, so the mission runs to its (shortened) time limit.
    extra = {"faults.losses": [{"t_s": 200.0, "robot": 3}], "mission.time_limit_s": 3600.0}
    sc = Scenario.load("paper_250m").with_overrides({**SHORT, **extra})
    world = World(sc)
    run_world(world, make_policy(sc.mission.policy, sc.mission.policy_params))
    return world


def test_figures_and_animation_of_a_mission_with_a_failure(with_loss, tmp_path):
    world = with_loss
    paths = mf.mission_figures(world, tmp_path, max_frames=12)
    assert sorted(p.name for p in paths) == sorted([*mf.FIGURE_NAMES, "mission.gif"])
    with Image.open(tmp_path / "mission.gif") as im:
        assert im.n_frames == 12
    # Nothing but the outputs: the temporary files were renamed or removed.
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)


def test_animation_without_a_world_draws_the_log_alone(with_loss, tmp_path):
    replay = MissionReplay.from_world(with_loss)
    out = animate(replay, tmp_path / "log.gif", max_frames=4)
    with Image.open(out) as im:
        assert im.n_frames == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.gif"]


def test_coverage_figure_notes_times_from_an_older_estimated_record(with_loss, tmp_path):
    t = FaceTimes.from_world(with_loss)
    est = FaceTimes(t.imaged_t_s, t.delivered_t_s, exact=False)
    assert mf.coverage_vs_time(with_loss, est, tmp_path / "c.png").stat().st_size > 0


def test_every_activity_and_status_of_the_world_has_its_colour():
    from caveswarm.sim.world import ACTIVITIES, STATUS_NAMES
    from caveswarm.viz.mission_draw import ACTIVITY_COLOURS, STATUS_STYLE

    assert set(ACTIVITY_COLOURS) == set(ACTIVITIES)
    assert set(STATUS_STYLE) == set(STATUS_NAMES)
