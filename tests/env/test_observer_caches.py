"""The Observer's shortcuts give the numbers of the plain computations, bit for bit: stations
re-read only for robots that moved, frontiers only where needed, observation columns kept
between refreshes, hop targets memoised per robot, the teammate distances without a norm over
an (N, N, 3) array, and the env's batched dict building. The references below are the plain
computations (as the Observer made them before the shortcuts); the cave has branches so that
robots stand on several passages."""

from __future__ import annotations

import numpy as np

from caveswarm.cave.passage import along_passage, along_stations, passage_groups
from caveswarm.env import parallel_env
from caveswarm.env import spaces as sp
from caveswarm.env.observer import Observer
from caveswarm.sim.world import ACTIVE, FAILED

BRANCHED = {"cave.n_branches": 2, "team.n_robots": 8}


def _ref_window(ob, lo_m, hi_m):
    b, p = ob.bins, ob.passage
    lo = b.offset[p] + np.clip(np.floor(lo_m / sp.BIN_M).astype(np.int64), 0, b.n_bins[p])
    hi = b.offset[p] + np.clip(np.floor(hi_m / sp.BIN_M).astype(np.int64), 0, b.n_bins[p])
    tgt = ob.cum_target[hi] - ob.cum_target[lo]
    img = ob.cum_imaged[hi] - ob.cum_imaged[lo]
    return np.where(tgt > 0, img / np.maximum(tgt, 1e-12), 1.0)


def _ref_nearest_open(ob):
    b = ob.bins
    out = np.full(ob.station.shape, np.nan)
    for k in np.unique(ob.passage):
        sel = ob.passage == k
        open_b = np.flatnonzero(ob.open_bin[b.offset[k] : b.offset[k] + b.n_bins[k]])
        if open_b.size == 0:
            continue
        centre = (open_b + 0.5) * sp.BIN_M
        s = ob.station[sel]
        j = np.clip(np.searchsorted(centre, s), 0, centre.size - 1)
        jm = np.maximum(j - 1, 0)
        c1, c0 = centre[j], centre[jm]
        out[sel] = np.where(np.abs(c1 - s) < np.abs(c0 - s), c1, c0)
    return out


def _ref_mates(world, ob, alive):
    far = 2.0 * world.scenario.radio.range_m
    s, p = ob.station, ob.passage
    d = np.linalg.norm(world.pos[:, None, :] - world.pos[None, :, :], axis=2)
    same = (p[:, None] == p[None, :]) & alive[None, :] & ~np.eye(world.n, dtype=bool)
    ds = s[None, :] - s[:, None]
    ahead = np.where(same & (ds > 1e-6), d, np.inf).min(axis=1, initial=np.inf)
    behind = np.where(same & (ds <= 1e-6), d, np.inf).min(axis=1, initial=np.inf)
    behind = np.minimum(behind, np.linalg.norm(world.pos - world.cave.base1, axis=1))
    return np.minimum(ahead, far), np.minimum(behind, far)


def _ref_along(cave, positions, delta_m, offset_m, radius_m):
    pos = np.asarray(positions, np.float64).reshape(-1, 3)
    station, _, passage = cave.locate(pos)
    delta = np.broadcast_to(np.asarray(delta_m, np.float64), station.shape)
    offset = np.broadcast_to(np.asarray(offset_m, np.float64), station.shape)
    out = np.full(pos.shape, np.nan)
    for k in np.unique(passage):
        sel = passage == k
        p = cave.passages[int(k)]
        s = np.clip(station[sel] + delta[sel], p.station_m[0], p.station_m[-1])
        out[sel] = cave.floor_point(s, int(k), offset[sel])
    out[:, 2] += radius_m
    return out


def _spread_over_passages(penv, rng):
    """Put the (stowed) team down in the cave, robots on every passage, before any step:
    random actions from the rim would hardly reach the branches in a short test."""
    world = penv.world
    cave = world.cave
    for i in range(world.n):
        p = cave.passages[i % len(cave.passages)]
        world.pos[i] = p.floor[rng.integers(len(p.floor) // 4, len(p.floor))] + [
            0.0, 0.0, world.robot.radius_m]  # fmt: skip
    world.status[:] = ACTIVE
    world._links_dirty = True


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_observer_caches_match_a_fresh_observer_every_step():
    """Every step, the env's Observer (caches warm) agrees bit for bit with one built afresh
    from the world (nothing cached) and with the plain computations."""
    penv = parallel_env("straight_60m_5", overrides=BRANCHED)
    penv.reset(seed=2)
    rng = np.random.default_rng(2)
    _spread_over_passages(penv, rng)
    obs, rew, term, trunc, infos = penv.step({a: sp.HOLD for a in penv.agents})
    passages, held = set(), 0
    for _ in range(120):
        if not penv.agents:
            break
        world, ob = penv.world, penv.observer
        fresh = Observer(world, ob.hold_s, ob.max_hop_m, ob.exact_masks, ob.bins)
        for name in ("station", "offset", "passage", "_frontier", "imaged_bin", "cum_imaged"):
            assert _same(getattr(ob, name), getattr(fresh, name)), name
        assert _same(ob._frontier, _ref_nearest_open(ob))
        assert _same(ob.observe(world), fresh.observe(world))
        assert _same(ob.observe(world), penv._obs)
        mask, targets = ob.masks(world)
        mask_f, targets_f = fresh.masks(world)
        assert _same(mask, mask_f) and _same(targets, targets_f)
        assert _same(mask, penv._mask) and _same(targets, penv._targets)
        alive = world.status != FAILED
        for got, ref in zip(ob._mates(world, alive), _ref_mates(world, ob, alive), strict=True):
            assert _same(got, ref)
        behind, ahead = ob._windows()
        assert _same(ahead, _ref_window(ob, ob.station, ob.station + sp.WINDOW_M))
        assert _same(behind, _ref_window(ob, ob.station - sp.WINDOW_M, ob.station))
        passages.update(ob.passage.tolist())
        acts = {}
        for a in penv.agents:
            acts[a] = int(rng.choice(np.flatnonzero(infos[a]["action_mask"])))
            held += acts[a] in (sp.HOLD, sp.PANORAMA)
        obs, rew, term, trunc, infos = penv.step(acts)
    assert len(passages) > 1, passages  # robots on more than one passage
    assert penv.world.imaged.any()  # panoramas: the map changed too
    assert held > 0


def test_along_stations_matches_along_passage_row_by_row():
    penv = parallel_env("straight_60m_5", overrides=BRANCHED)
    penv.reset(seed=0)
    cave, radius = penv.world.cave, penv.world.robot.radius_m
    rng = np.random.default_rng(0)
    # Points near every passage (so several passages at once), deltas and offsets.
    pts = np.concatenate([p.floor[rng.integers(0, len(p.floor), 10)] for p in cave.passages])
    pts = pts + rng.normal(0.0, 0.3, pts.shape) + [0.0, 0.0, radius]
    delta = rng.uniform(-30.0, 30.0, len(pts))
    offset = rng.uniform(-1.0, 1.0, len(pts))
    ref = _ref_along(cave, pts, delta, offset, radius)
    assert _same(along_passage(cave, pts, delta, offset, radius), ref)
    station, _, passage = cave.locate(pts)
    assert len(np.unique(passage)) > 1
    assert _same(along_stations(cave, station, passage, delta, offset, radius), ref)
    # Row by row: any subset, and one passage alone (the slice path), the same rows.
    for k, sel in passage_groups(passage):
        rows = np.flatnonzero(sel)
        assert (passage[rows] == k).all()
        got = along_stations(cave, station[rows], passage[rows], delta[rows], offset[rows],
                             radius)  # fmt: skip
        assert _same(got, ref[rows])
    assert passage_groups(np.zeros(0, np.int64)) == []


def test_mates_without_the_norm_are_bitwise_the_norm():
    """Squared distances summed as x + y + z and the root after the minimum: the numbers of
    np.linalg.norm over the (N, N, 3) array, on random teams far from the origin too."""
    penv = parallel_env("straight_60m_5", overrides=BRANCHED)
    penv.reset(seed=0)
    world, ob = penv.world, penv.observer
    rng = np.random.default_rng(1)
    for scale in (1.0, 1e3, 1e5):
        pos = rng.normal(0.0, scale, (world.n, 3))
        world.pos[:] = pos
        ob.refresh(world)
        alive = rng.random(world.n) < 0.8
        for got, ref in zip(ob._mates(world, alive), _ref_mates(world, ob, alive), strict=True):
            assert _same(got, ref)


def test_returned_observations_and_infos_are_each_agents_own():
    """Changing one agent's observation, infos or mask changes nobody else's, nor the env's."""
    for kw in ({}, {"dict_obs": True}):
        penv = parallel_env("straight_60m_5", **kw)
        obs, infos = penv.reset(seed=0)
        acts = {a: sp.HOLD for a in penv.agents}
        obs, rew, term, trunc, infos = penv.step(acts)
        a, b = penv.agents[:2]
        state = penv.state().copy()
        mask = penv._mask.copy()
        first = obs[a]["observation"] if kw else obs[a]
        before = (obs[b]["observation"] if kw else obs[b]).copy()
        first[:] = 7.0
        infos[a]["action_mask"][:] = 0
        infos[a]["t_s"] = -1.0
        assert _same(obs[b]["observation"] if kw else obs[b], before)
        assert infos[b]["action_mask"].any() and infos[b]["t_s"] >= 0.0
        assert _same(penv.state(), state) and _same(penv._mask, mask)
        assert infos[a] is not infos[b]


def test_caches_start_afresh_on_reset():
    """A reset after a long episode gives what a new env's reset gives, step for step."""
    def run(penv, seed):
        obs, infos = penv.reset(seed=seed)
        rng = np.random.default_rng(seed)
        out = [penv.state().tobytes()]
        for _ in range(25):
            if not penv.agents:
                break
            acts = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"])))
                    for a in penv.agents}  # fmt: skip
            obs, rew, term, trunc, infos = penv.step(acts)
            out.append((penv.state().tobytes(), penv._mask.tobytes(), penv._targets.tobytes()))
        return out

    used = parallel_env("straight_60m_5", overrides=BRANCHED)
    run(used, 5)
    assert run(used, 6) == run(parallel_env("straight_60m_5", overrides=BRANCHED), 6)


def test_into_box_is_clip_of_nan_to_num():
    from caveswarm.env.observer import into_box

    rng = np.random.default_rng(2)
    o = rng.normal(0.0, 3.0, (36, sp.OBS_DIM))
    o[0, 1], o[2, 3], o[4, 5] = np.nan, np.inf, -np.inf
    want = np.clip(np.nan_to_num(o, nan=0.0, posinf=0.0, neginf=0.0), sp.OBS_LOW, sp.OBS_HIGH)
    np.testing.assert_array_equal(into_box(o.copy()), want)
