"""`World.fresh`: a new mission over the same cave shares no mutable state with another one, and
is what `World(scenario)` builds; `CoverageMap.fresh` the same for the map."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import BaseModel

from caveswarm.policies import RandomTeam
from caveswarm.sim.planner import HopPlanner
from caveswarm.sim.world import World
from tests.sim.test_world import scenario

# Immutable values, and the scenario's configuration (pydantic models a mission only reads;
# a reseeded scenario is a copy sharing the unchanged sections).
_LEAVES = (str, bytes, int, float, bool, complex, type(None), type, range, BaseModel)


def _mutables(obj, stop: set[int]) -> dict[int, str]:
    """Every mutable object reachable from `obj` (through attributes, containers and array
    bases), by id, with a path to it; objects in `stop` (what may be shared) are not entered."""
    out: dict[int, str] = {}
    todo = [(obj, "world")]
    seen: set[int] = set()
    while todo:
        o, path = todo.pop()
        if id(o) in seen or id(o) in stop or isinstance(o, _LEAVES) or callable(o) \
                and not hasattr(o, "__dict__"):  # fmt: skip
            continue
        seen.add(id(o))
        if isinstance(o, np.ndarray):
            if o.flags.writeable:
                out[id(o)] = path
            if o.base is not None:
                todo.append((o.base, path + ".base"))
            continue
        if isinstance(o, np.random.Generator | np.random.BitGenerator):
            out[id(o)] = path
            continue
        if isinstance(o, dict):
            out[id(o)] = path
            todo.extend((v, f"{path}[{k!r}]") for k, v in o.items())
            continue
        if isinstance(o, list | set | bytearray):
            out[id(o)] = path
            todo.extend((v, f"{path}[{i}]") for i, v in enumerate(o))
            continue
        if isinstance(o, tuple | frozenset):
            todo.extend((v, f"{path}[{i}]") for i, v in enumerate(o))
            continue
        d = getattr(o, "__dict__", None)
        if d is not None:
            out[id(o)] = path
            todo.extend((v, f"{path}.{k}") for k, v in d.items())
        for k in getattr(type(o), "__slots__", ()):
            if hasattr(o, k):
                todo.append((getattr(o, k), f"{path}.{k}"))
    return out


def _geometry(world: World) -> set[int]:
    """What worlds of one cave are meant to share: the cave, the robot and mobility models,
    the map's geometry (everything of the map but what captures write) and the plan memo."""
    cov = world.coverage
    shared = {
        id(world.cave),
        id(world.robot),
        id(world.mobility),
        id(world.hop_config),
        id(world.rig),
        id(world.scenario),
        id(world.options),
        id(world.planner.memo),
    }
    shared |= {
        id(v) for k, v in vars(cov).items() if k not in ("best_res_mm2_per_px", "t_s", "robot")
    }
    return shared


@pytest.fixture(scope="module")
def template() -> World:
    return World(scenario(**{"faults.robot_mtbf_s": 4000.0}))


def test_two_episodes_share_no_mutable_state(template):
    a = template.fresh(1)
    policy = RandomTeam()
    policy.reset(a)
    for _ in range(40):  # play one episode a while: every kind of state gets written
        a.step(policy.act(a))
    b = template.fresh(2)
    stop = _geometry(template)
    ma, mb = _mutables(a, stop), _mutables(b, stop)
    shared = ma.keys() & mb.keys()
    assert not shared, sorted(ma[k] for k in shared)
    assert not (ma.keys() & _mutables(template, stop).keys())
    b.messages = a.messages  # a leak, planted: the walk finds it
    assert id(a.messages) in _mutables(a, stop).keys() & _mutables(b, stop).keys()
    # and the shared geometry is the template's own, not copies
    assert a.cave is template.cave and b.coverage.tree is template.coverage.tree
    assert b.planner.memo is template.planner.memo and b.planner is not template.planner


def test_fresh_world_is_what_the_constructor_builds(template):
    """After another episode played on the template's geometry, `fresh(seed)` equals a World
    built from scratch with that seed, attribute by attribute, and then runs the same."""
    a = template.fresh(5)
    policy = RandomTeam()
    policy.reset(a)
    for _ in range(30):
        a.step(policy.act(a))
    got = template.fresh(7)
    ref = World(template.scenario.model_copy(update={"seed": 7}), cave=template.cave)
    assert vars(got).keys() == vars(ref).keys()
    for k in ("pos", "fuel_kg", "status", "busy_until", "time_in_s", "delivered_res",
              "imaged", "rest_points", "target_mask"):  # fmt: skip
        np.testing.assert_array_equal(getattr(got, k), getattr(ref, k), err_msg=k)
    np.testing.assert_array_equal(got.faults.robot_fail_s, ref.faults.robot_fail_s)
    np.testing.assert_array_equal(got.coverage.best_res_mm2_per_px,
                                  ref.coverage.best_res_mm2_per_px)  # fmt: skip
    assert got.t == 0.0 and len(got.log) == 0 and not got.messages and not got.done
    runs = []
    for w in (got, ref):
        p = RandomTeam()
        p.reset(w)
        for _ in range(25):
            w.step(p.act(w))
        runs.append([(e.t_s, e.robot, e.action, e.outcome) for e in w.log])
    assert runs[0] == runs[1]


def test_shared_geometry_is_read_only(template):
    w = template.fresh(3)
    with pytest.raises(ValueError):
        w.target_mask[0] = not w.target_mask[0]
    with pytest.raises(ValueError):
        w.rest_points[0, 0] = 0.0


def test_coverage_fresh_is_a_blank_map_of_the_same_geometry(template):
    cov = template.fresh(4).coverage
    w = template.fresh(4)
    w.coverage.capture(w.rest_points[len(w.rest_points) // 2][None], np.zeros(1), t_s=np.zeros(1),
                       robot_ids=np.zeros(1, np.int64))  # fmt: skip
    assert np.isfinite(w.coverage.best_res_mm2_per_px).any()
    new = w.coverage.fresh()
    assert np.isinf(new.best_res_mm2_per_px).all() and np.isnan(new.t_s).all()
    assert (new.robot == -1).all() and new.triangles is cov.triangles
    assert np.isfinite(w.coverage.best_res_mm2_per_px).any()  # the old map keeps its images
    assert np.isinf(cov.best_res_mm2_per_px).all()  # and another map is untouched


def test_planner_sharing_memo_keeps_its_own_queue(template):
    p = template.planner
    q = p.sharing_memo()
    assert isinstance(q, HopPlanner) and q.memo is p.memo and q._ahead is not p._ahead
