"""The step's shortcuts: the activity table, the kind-ordered start, the no-fault skip."""

from __future__ import annotations

import numpy as np

from caveswarm.cave.passage import along_passage
from caveswarm.config import Scenario
from caveswarm.sim import activity as A
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.world import ACTIVITIES, FAILED, STOWED, World


def _small(**overrides) -> World:
    base = {"cave.length_m": 120.0, "team.n_robots": 6}
    return World(Scenario.load("paper_250m").with_overrides({**base, **overrides}))


def test_activity_table_matches_the_rules():
    """One lookup gives what the rules say: failed, else busy -> the action's activity,
    else waiting on the surface or idle below."""
    for status in (STOWED, A.ACTIVE, FAILED):
        for busy in (False, True):
            for kind in range(-1, max(a.value for a in Act) + 1):
                if status == FAILED:
                    want = ACTIVITIES.index("failed")
                elif busy:
                    want = A.ACTIVITY_OF[max(kind, 0)]
                else:
                    want = 0 if status == STOWED else 1
                assert A.ACTIVITY_BY_STATE[status, int(busy), kind + 1] == want


def test_orders_start_in_kind_order():
    """Orders given in one step start hold, idle, panorama, descend, ascend, hop/travel,
    whatever the robots' order."""
    w = _small()
    w.step(Actions.none(w.n).set(np.arange(w.n), Act.DESCEND))
    while not w.free.all():
        w.step()
    a = Actions.none(w.n)
    target = along_passage(w.cave, w.pos[:1], 5.0, 0.0, w.robot.radius_m)
    a.set(0, Act.HOP, target).set(1, Act.PANORAMA).set(2, Act.HOLD, duration_s=5.0)
    a.set(3, Act.ASCEND)
    first = len(w.log)
    w.step(a)
    started = [(e.robot, e.action) for e in w.log.events[first:] if e.outcome == "started"]
    assert started == [(2, "hold"), (1, "panorama"), (3, "ascend"), (0, "hop")]


def test_no_faults_means_no_fault_work_and_a_loss_still_happens():
    w = _small()
    assert not w._faults_scheduled()
    lossy = _small(**{"faults.losses": [{"robot": 1, "t_s": 40.0}]})
    assert lossy._faults_scheduled()
    lossy.step(Actions.none(lossy.n).set(np.arange(lossy.n), Act.DESCEND))
    while lossy.t < 40.0 and not lossy.done:
        lossy.step()
    assert lossy.status[1] == FAILED


def test_imaged_faces_follow_the_map():
    """`World.imaged` is the map's faces at the target resolution after every step, and
    it only grows (the observer reads a change of its size as a change of the set)."""
    w = _small()
    w.step(Actions.none(w.n).set(np.arange(w.n), Act.DESCEND))
    changes = 0
    for k in range(40):
        while not w.free.any():
            w.step()
        before = w.imaged.copy()
        free = np.flatnonzero(w.free)
        order = Actions.none(w.n)
        if k % 2:
            order.set(free, Act.PANORAMA)
        else:
            order.set(free, Act.HOP, along_passage(w.cave, w.pos[free], 4.0, 0.0,
                                                   w.robot.radius_m))  # fmt: skip
        w.step(order)
        now = w.coverage.best_res_mm2_per_px <= w.res_target
        assert np.array_equal(w.imaged, now)
        changed = not np.array_equal(before, now)
        assert not (before & ~now).any()  # nothing imaged is ever lost
        assert changed == (np.count_nonzero(now) != np.count_nonzero(before))
        changes += changed
    assert changes >= 2  # the walk imaged new wall more than once
