"""The mesh-checked planner (`physics.hop_planner`): refusal reasons, arcs that stay free."""

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.physics.ballistics import arc_points
from caveswarm.physics.hop_plan import (
    HopConfig,
    HopPlan,
    Infeasible,
    plan_hops_analytic,
    rest_position,
)
from caveswarm.physics.hop_planner import plan_hops

G_MARS = 3.711
R_ROBOT = 0.15


# ------------------------------------------------------------------ mesh-checked reasons


def _floor(x, y=0.0):
    return [x, y, R_ROBOT]


def test_each_infeasibility_reason(box_cave):
    cave = box_cave
    start = np.array([_floor(5.0)] * 5)
    target = np.array(
        [
            _floor(15.0),  # OK
            [15.0, 0.0, 2.9],  # free-space target above the reachable apex: ceiling too low
            _floor(15.0),  # not enough propellant
            [15.0, 0.0, R_ROBOT + 0.5],  # floor target that is not on the floor
            _floor(15.0, 2.5),  # outside the cave: no floor there
        ]
    )
    on_floor = np.array([True, False, True, True, True])
    fuel = np.array([0.5, 0.5, 1e-4, 0.5, 0.5])
    p = plan_hops(cave, start, target, fuel_kg=fuel, target_on_floor=on_floor)
    assert p.reason[0] == Infeasible.OK
    assert p.reason[1] == Infeasible.CEILING_TOO_LOW
    assert p.reason[2] == Infeasible.NOT_ENOUGH_PROPELLANT
    assert p.reason[3] == Infeasible.TARGET_NOT_ON_FLOOR
    assert p.reason[4] == Infeasible.TARGET_NOT_ON_FLOOR
    # 30 m under a 3 m ceiling needs 13.4 m/s; without a ceiling 10.55 m/s would do.
    a, b = np.array([_floor(5.0)]), np.array([_floor(35.0)])
    v_free = np.sqrt(G_MARS * 30.0)
    assert plan_hops(cave, a, b).reason[0] == Infeasible.OK
    fast = HopConfig(max_launch_speed_mps=v_free * 1.2)
    assert plan_hops(cave, a, b, config=fast).reason[0] == Infeasible.CEILING_TOO_LOW
    slow = HopConfig(max_launch_speed_mps=v_free * 0.9)
    assert plan_hops(cave, a, b, config=slow).reason[0] == Infeasible.SPEED_LIMIT
    assert p.reason_names()[2] == "NOT_ENOUGH_PROPELLANT"
    # Packed rows (the World's plan memo) give back every field, NaN rows, flags and reasons
    # included, bit for bit and with its dtype.
    back = HopPlan.unpacked(p.packed())
    for f in fields(HopPlan):
        a, b = getattr(p, f.name), getattr(back, f.name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f.name


def test_wall_of_rock_blocks(box_cave):
    from dataclasses import replace

    cave = replace(box_cave, balls=np.array([[10.0, 0.0, 1.4, 2.2]]))  # plugs the tube
    p = plan_hops(cave, np.array([_floor(5.0)]), np.array([_floor(15.0)]))
    assert p.reason[0] == Infeasible.BLOCKED


def test_boulder_forces_higher_arc(box_cave):
    from dataclasses import replace

    # Short hop whose cheapest (45 degree) arc clips a boulder: a higher arc must be chosen.
    cave = replace(box_cave, balls=np.array([[10.0, 0.0, 0.0, 0.45]]))
    start, tgt = np.array([_floor(9.0)]), np.array([_floor(11.0)])
    free = plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)
    p = plan_hops(cave, start, tgt)
    assert p.feasible[0]
    assert p.apex_m[0] > free.apex_m[0]
    assert p.dv_launch_mps[0] > free.dv_launch_mps[0]


def test_roof_bump_forces_lower_arc_or_refuses(box_cave):
    from dataclasses import replace

    start, tgt = np.array([_floor(5.0)]), np.array([_floor(25.0)])
    free = plan_hops(box_cave, start, tgt)
    # A rock bulge hanging from the roof mid-way (its lowest point 1.8 m above the floor):
    # the planner must pass under it with a lower, faster arc.
    bump = replace(box_cave, balls=np.array([[15.0, 0.0, 3.8, 2.0]]))
    p = plan_hops(bump, start, tgt)
    assert p.feasible[0]
    assert p.apex_m[0] < 1.8 - 0.15 - 0.10 - 0.15 + 1e-9 < free.apex_m[0]
    assert p.dv_launch_mps[0] > free.dv_launch_mps[0]
    # Bulge down to 0.45 m: no arc fits under it, and the failure is at the roof.
    low = replace(box_cave, balls=np.array([[15.0, 0.0, 3.0, 2.55]]))
    assert plan_hops(low, start, tgt).reason[0] == Infeasible.CEILING_TOO_LOW


def test_mesh_planner_matches_analytic_in_clear_box(box_cave):
    rng = np.random.default_rng(0)
    K = 50
    x0 = rng.uniform(2, 25, K)
    start = np.column_stack([x0, rng.uniform(-1, 1, K), np.full(K, R_ROBOT)])
    tgt = np.column_stack([x0 + rng.uniform(1, 30, K), rng.uniform(-1, 1, K), np.full(K, R_ROBOT)])
    a = plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)
    # An exact flat ceiling needs no faceting allowance.
    m = plan_hops(box_cave, start, tgt, config=HopConfig(ceiling_allowance_m=0.0))
    assert m.feasible.all()
    assert np.allclose(m.dv_total_mps, a.dv_total_mps, rtol=1e-9)


# ------------------------------------------------------------------ property: arcs stay free


_CAVES: dict[int, object] = {}


def _cave(which: int):
    """Three small generated caves, built once (kept out of hypothesis' reprs)."""
    if which not in _CAVES:
        from caveswarm.cave import generate, preset

        specs = [
            (preset("paper", length_m=120.0), 7),
            (preset("paper", length_m=120.0, boulders_per_100m=15.0), 11),
            (preset("earth_analogue", length_m=120.0), 5),
        ]
        spec, seed = specs[which]
        _CAVES[which] = generate(spec, seed=seed)
    return _CAVES[which]


_ARC_CASES = dict(
    which=st.integers(0, 2),
    seed=st.integers(0, 2**32 - 1),
    max_hop=st.floats(1.0, 40.0),
)


@settings(max_examples=12, deadline=None)
@given(**_ARC_CASES)
def test_no_planned_arc_leaves_free_space(which, seed, max_hop):
    _check_arcs_stay_free(which, seed, max_hop)


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(**_ARC_CASES)
def test_no_planned_arc_leaves_free_space_many(which, seed, max_hop):
    _check_arcs_stay_free(which, seed, max_hop)


def _check_arcs_stay_free(which, seed, max_hop):
    cave = _cave(which)
    rng = np.random.default_rng(seed)
    K = 40
    s0 = rng.uniform(5.0, 110.0, K)
    s1 = np.clip(s0 + rng.uniform(-max_hop, max_hop, K), 3.0, 115.0)
    w = float(cave.spec.width_m)
    a = rest_position(cave, cave.floor_point(s0, 0, rng.uniform(-0.3, 0.3, K) * w)[:, :2])
    b = rest_position(cave, cave.floor_point(s1, 0, rng.uniform(-0.3, 0.3, K) * w)[:, :2])
    cfg = HopConfig()
    # Starts must be valid resting places (robots are only ever where they could land);
    # targets are left unfiltered: the planner must refuse the bad ones itself.
    good = np.isfinite(a[:, 2]) & np.isfinite(b[:, 2])
    good &= cave.clearance(np.where(np.isfinite(a), a, 0.0)) >= R_ROBOT - cfg.contact_tol_m
    p = plan_hops(cave, a[good], b[good], config=cfg)
    ok = p.feasible
    if not ok.any():
        return
    from caveswarm.physics.body import gravity_mps2

    g = gravity_mps2(cave.spec.body)
    pts = arc_points(p.start[ok], p.v0_vec[ok], p.t_flight_s[ok], g, 97)
    clear = cave.clearance(pts.reshape(-1, 3)).reshape(pts.shape[:2])
    # The robot ball never touches rock (a few mm of mesh tolerance at the floor contacts) ...
    assert clear.min() >= R_ROBOT - cfg.contact_tol_m - 0.01
    # ... and keeps (nearly) its margin once clear of the launch and landing contact zones.
    d_end = np.minimum(
        np.linalg.norm(pts - p.start[ok][:, None], axis=2),
        np.linalg.norm(pts - p.target[ok][:, None], axis=2),
    )
    mid = d_end >= cfg.contact_zone_m
    if mid.any():
        assert clear[mid].min() >= R_ROBOT + 0.5 * cfg.margin_m
    # Landing is where it was planned.
    assert np.allclose(pts[:, -1], p.target[ok], atol=1e-6)


def test_hops_are_planned_one_by_one(monkeypatch):
    """A hop's plan does not depend on the batch around it (the World's memo and the
    planner's blocks rely on it): a batch planned whole, in blocks and one at a time agree."""
    import caveswarm.physics.hop_planner as hop

    cave = _cave(1)
    rng = np.random.default_rng(3)
    K = 30
    s0 = rng.uniform(5.0, 110.0, K)
    s1 = np.clip(s0 + rng.uniform(-25.0, 25.0, K), 3.0, 115.0)
    a = rest_position(cave, cave.floor_point(s0, 0, rng.uniform(-0.3, 0.3, K))[:, :2])
    b = rest_position(cave, cave.floor_point(s1, 0, rng.uniform(-0.3, 0.3, K))[:, :2])
    b[::6, 2] += 1.0  # some targets off the floor: refused rows in every block
    whole = plan_hops(cave, a, b)
    monkeypatch.setattr(hop, "_PLAN_BLOCK", 7)
    blocks = plan_hops(cave, a, b)
    single = [plan_hops(cave, a[i : i + 1], b[i : i + 1]) for i in range(K)]
    for f in ("reason", "v0_vec", "t_flight_s", "propellant_kg", "apex_m"):
        np.testing.assert_array_equal(getattr(blocks, f), getattr(whole, f))
        np.testing.assert_array_equal(
            np.concatenate([getattr(p, f) for p in single]), getattr(whole, f)
        )
    assert whole.feasible.any() and not whole.feasible.all()  # both kinds of row are covered
