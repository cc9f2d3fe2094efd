from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.physics import SphereX
from caveswarm.physics.hop import (
    HopConfig,
    HopPlan,
    Infeasible,
    arc_points,
    ballistic_min_dv,
    execute_hops,
    plan_hops,
    plan_hops_analytic,
    rest_position,
    skylight_ascent,
    skylight_descent,
)
from caveswarm.physics.rocket import propellant_for_delta_v_kg

G_MARS = 3.711
R_ROBOT = 0.15


# ------------------------------------------------------------------ analytic core


def test_flat_ground_range_equation_and_time_of_flight():
    R = np.array([1.0, 5.0, 30.0, 100.0])
    out = ballistic_min_dv(R, 0.0, np.inf, G_MARS)
    # Minimum-speed hop on level ground: 45 degrees, R = v^2 / g, T = 2 v sin(45) / g.
    assert np.allclose(out["angle_rad"], np.pi / 4)
    assert np.allclose(out["v0"], np.sqrt(G_MARS * R))
    assert np.allclose(out["t_flight_s"], 2 * out["v0"] * np.sin(np.pi / 4) / G_MARS)
    assert np.allclose(out["apex_m"], R / 4)
    assert np.allclose(out["dv_launch"], out["v0"])


def test_ceiling_limited_flat_hop_closed_form():
    # Apex capped at h: T = 2 sqrt(2 h / g), vx = R / T, range equation R = v^2 sin(2a) / g.
    R, h = 30.0, 2.6
    out = ballistic_min_dv(R, 0.0, h, G_MARS)
    T = 2 * np.sqrt(2 * h / G_MARS)
    assert out["t_flight_s"] == pytest.approx(T)
    assert out["apex_m"] == pytest.approx(h)
    v, a = out["v0"], out["angle_rad"]
    assert v**2 * np.sin(2 * a) / G_MARS == pytest.approx(R)
    assert v == pytest.approx(np.hypot(R / T, np.sqrt(2 * G_MARS * h)))


def test_infeasible_when_target_above_cap():
    out = ballistic_min_dv(10.0, 2.0, 1.5, G_MARS)
    assert np.isnan(out["v0"]) and np.isnan(out["t_flight_s"])


@settings(max_examples=200, deadline=None)
@given(
    R=st.floats(0.0, 60.0),
    dz=st.floats(-10.0, 10.0),
    cap=st.one_of(st.floats(0.05, 20.0), st.just(np.inf)),
    g=st.sampled_from([1.62, 3.711, 9.80665]),
)
def test_arc_hits_target_under_cap_and_is_minimal(R, dz, cap, g):
    out = ballistic_min_dv(R, dz, cap, g)
    if cap < max(dz, 0.0) - 1e-9 or (R > 0 and cap <= 0 and dz == 0):
        assert np.isnan(out["v0"])
        return
    if R < 1e-6 and abs(dz) < 1e-6:
        return
    v, a, T = float(out["v0"]), float(out["angle_rad"]), float(out["t_flight_s"])
    vx, vz = v * np.cos(a), v * np.sin(a)
    assert vx * T == pytest.approx(R, abs=1e-6)
    assert vz * T - 0.5 * g * T**2 == pytest.approx(dz, abs=1e-6)
    assert vz - g * T <= 1e-9  # lands descending (or at the apex)
    assert float(out["apex_m"]) <= cap + 1e-9
    assert float(out["apex_m"]) == pytest.approx(max(vz, 0) ** 2 / (2 * g), abs=1e-9)
    # Brute force over launch angles: no admissible arc is slower.
    if R > 0.01:
        th = np.linspace(1e-4, np.pi / 2 - 1e-4, 20001)
        denom = 2 * np.cos(th) ** 2 * (R * np.tan(th) - dz)
        ok = denom > 0
        v2 = np.where(ok, g * R**2 / np.where(ok, denom, 1), np.inf)
        vzs = np.sqrt(v2) * np.sin(th)
        tland = R / (np.sqrt(v2) * np.cos(th))
        adm = ok & (vzs**2 / (2 * g) <= cap) & (vzs - g * tland <= 0)
        if adm.any():
            assert v <= np.sqrt(v2[adm].min()) * (1 + 1e-6) + 1e-9


# ------------------------------------------------------------------ costs


def test_propellant_is_rocket_equation_and_mass_never_below_dry():
    robot = SphereX()
    K = 64
    rng = np.random.default_rng(3)
    pos = np.column_stack([np.zeros(K), np.zeros(K), np.full(K, R_ROBOT)])
    fuel = np.full(K, robot.propellant_kg)
    alive = np.ones(K, dtype=bool)
    for _ in range(200):
        step = rng.uniform(2.0, 30.0, K)
        tgt = pos + np.column_stack([step, np.zeros(K), np.zeros(K)])
        p = plan_hops_analytic(pos, tgt, G_MARS, fuel_kg=fuel, robot=robot, ceiling_z=3.0)
        ok = p.feasible & alive
        m0 = robot.dry_mass_kg + fuel
        expect = propellant_for_delta_v_kg(robot.isp_s, m0, p.dv_total_mps)
        assert np.allclose(p.propellant_kg[ok], expect[ok])
        assert np.all(p.reason[alive & ~p.feasible] == Infeasible.NOT_ENOUGH_PROPELLANT)
        fuel = np.where(ok, fuel - p.propellant_kg, fuel)
        pos = np.where(ok[:, None], tgt, pos)
        alive &= p.feasible
        assert np.all(fuel >= 0.0)
        assert np.all(robot.dry_mass_kg + fuel >= robot.dry_mass_kg)
    assert not alive.any()  # everyone ran dry eventually, and was refused, not overdrawn


def test_landing_modes():
    start = np.array([[0.0, 0.0, R_ROBOT]])
    tgt = np.array([[20.0, 0.0, R_ROBOT - 2.0]])  # downhill: lands faster than launched
    soft = plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)
    v0, vl = soft.v0_mps[0], soft.landing_speed_mps[0]
    assert vl == pytest.approx(np.sqrt(v0**2 + 2 * G_MARS * 2.0))  # energy conservation
    assert soft.dv_brake_mps[0] == pytest.approx(vl)
    assert soft.dv_total_mps[0] == pytest.approx(v0 + vl)
    assert not soft.hard_landing[0]
    passive = plan_hops_analytic(
        start, tgt, G_MARS, ceiling_z=3.0, config=HopConfig(landing="passive")
    )
    assert passive.dv_brake_mps[0] == 0.0 and passive.hard_landing[0]
    gentle = HopConfig(landing="passive", max_safe_impact_mps=50.0)
    assert not plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0, config=gentle).hard_landing[0]
    with pytest.raises(ConfigError):
        HopConfig(landing="bounce")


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
    import caveswarm.physics.hop as hop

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
        np.testing.assert_array_equal(np.concatenate([getattr(p, f) for p in single]),
                                      getattr(whole, f))
    assert whole.feasible.any() and not whole.feasible.all()  # both kinds of row are covered


# ------------------------------------------------------------------ execution noise


def _plan_some():
    K = 200
    rng = np.random.default_rng(1)
    start = np.column_stack([np.zeros(K), np.zeros(K), np.full(K, R_ROBOT)])
    tgt = start + np.column_stack([rng.uniform(5, 30, K), rng.uniform(-1, 1, K), np.zeros(K)])
    return plan_hops_analytic(start, tgt, G_MARS, ceiling_z=3.0)


def test_seeded_noise_is_reproducible():
    p = _plan_some()
    a = execute_hops(p, np.random.default_rng(42), G_MARS)
    b = execute_hops(p, np.random.default_rng(42), G_MARS)
    c = execute_hops(p, np.random.default_rng(43), G_MARS)
    assert np.array_equal(a.landing, b.landing)
    assert np.array_equal(a.propellant_kg, b.propellant_kg)
    assert not np.array_equal(a.landing, c.landing)
    assert np.all(a.miss_m > 0)


def test_mid_course_correction_reduces_miss_at_a_cost():
    p = _plan_some()
    plain = execute_hops(p, np.random.default_rng(5), G_MARS)
    mcc = execute_hops(p, np.random.default_rng(5), G_MARS, mid_course=True)
    assert np.median(mcc.miss_m) < 0.5 * np.median(plain.miss_m)
    assert np.all(mcc.dv_mcc_mps > 0) and np.all(plain.dv_mcc_mps == 0)
    assert np.mean(mcc.dv_total_mps) > np.mean(plain.dv_total_mps) - 1e-9


def test_noise_free_execution_lands_on_target():
    from caveswarm.physics.hop import HopNoise

    p = _plan_some()
    zero = HopNoise(speed_frac=0.0, pointing_rad=0.0, mcc_frac=0.0, mcc_floor_mps=0.0)
    out = execute_hops(p, np.random.default_rng(0), G_MARS, noise=zero)
    assert np.allclose(out.miss_m, 0.0, atol=1e-9)
    assert np.allclose(out.t_flight_s, p.t_flight_s)
    assert np.allclose(out.propellant_kg, p.propellant_kg)


# ------------------------------------------------------------------ skylight


def test_skylight_costs():
    H = 20.0
    hover = skylight_descent(H, G_MARS, mode="hover", speed_mps=2.0)
    assert float(hover["t_s"]) == pytest.approx(10.0)
    assert float(hover["dv_mps"]) == pytest.approx(G_MARS * 10.0)
    drop = skylight_descent(H, G_MARS)
    assert float(drop["dv_mps"]) > np.sqrt(2 * G_MARS * H)  # braking at finite thrust
    assert float(drop["dv_mps"]) < float(hover["dv_mps"])
    big = SphereX(thrust_n=1e6)
    assert float(skylight_descent(H, G_MARS, robot=big)["dv_mps"]) == pytest.approx(
        np.sqrt(2 * G_MARS * H), rel=1e-3
    )
    up = skylight_ascent(H, G_MARS)
    assert float(up["dv_mps"]) > np.sqrt(2 * G_MARS * H) and bool(up["feasible"])
    assert float(skylight_ascent(H, G_MARS, robot=big)["dv_mps"]) == pytest.approx(
        np.sqrt(2 * G_MARS * H), rel=1e-3
    )
    weak = SphereX(thrust_n=20.0)  # thrust below weight on Earth (3 kg * 9.81 = 29 N)
    assert not bool(skylight_ascent(H, 9.80665, robot=weak)["feasible"])
    assert not bool(skylight_descent(500.0, G_MARS, fuel_kg=0.01)["feasible"])
