"""Semantics of the caveswarm env beyond PettingZoo's checks: determinism over whole episodes,
agents leaving on failure, honest masks, observations inside their spaces, and the scripted
policies giving the same mission through the env as through `run_world`."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from caveswarm.env import parallel_env
from caveswarm.env import spaces as sp
from caveswarm.env.parallel import _template
from caveswarm.errors import ConfigError
from caveswarm.policies.bucket_brigade import BucketBrigade
from caveswarm.policies.random import RandomTeam
from caveswarm.sim.actions import Act, Actions
from caveswarm.sim.run import run_world
from caveswarm.sim.world import FAILED, World

SMALL = "straight_60m_5"


def _random_episode(penv, seed, n_steps, action_seed=0):
    obs, infos = penv.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    trace = []
    for _ in range(n_steps):
        if not penv.agents:
            break
        acts = {}
        for a in penv.agents:
            m = infos[a]["action_mask"]
            acts[a] = int(rng.choice(np.flatnonzero(m)))
        obs, rew, term, trunc, infos = penv.step(acts)
        trace.append(
            (
                sorted(obs),
                [obs[a].tobytes() for a in sorted(obs)],
                sorted(rew.items()),
                sorted(term.items()),
                sorted(trunc.items()),
                [infos[a]["t_s"] for a in sorted(infos)],
            )
        )
    return trace, penv.world.log.events


def test_full_episode_determinism():
    """Two envs, same seed, same actions: identical to the last step of the episode (PettingZoo
    1.27's parallel_seed_test compares one step only)."""
    a = _random_episode(parallel_env(SMALL), seed=3, n_steps=10**6)
    b = _random_episode(parallel_env(SMALL), seed=3, n_steps=10**6)
    assert len(a[0]) == parallel_env(SMALL).max_cycles  # ran to truncation
    assert a[0] == b[0]
    key = lambda e: (e.t_s, e.robot, e.action, e.outcome)  # noqa: E731
    assert [key(e) for e in a[1]] == [key(e) for e in b[1]]
    c = _random_episode(parallel_env(SMALL), seed=4, n_steps=30)
    assert c[0] != a[0][:30]


def test_reset_world_equals_a_fresh_world():
    """The cached-template reset builds what `World(scenario with seed)` builds."""
    penv = parallel_env(SMALL, faults__robot_mtbf_s=3000.0)
    penv.reset(seed=11)
    template, _ = _template(penv.scenario, penv.world_options)
    ref = World(penv.scenario.model_copy(update={"seed": 11}), cave=template.cave)
    w = penv.world
    np.testing.assert_array_equal(w.faults.robot_fail_s, ref.faults.robot_fail_s)
    assert w.rng["hops"].random() == ref.rng["hops"].random()
    assert w.rng["policy"].random() == ref.rng["policy"].random()


def test_agents_leave_exactly_on_failure():
    penv = parallel_env(SMALL, overrides={"faults.losses": [{"robot": 1, "t_s": 200.0}]})
    obs, infos = penv.reset(seed=0)
    left_at = None
    for _ in range(200):
        acts = {a: int(np.flatnonzero(infos[a]["action_mask"])[-1]) for a in penv.agents}
        t_before = penv.world.t
        obs, rew, term, trunc, infos = penv.step(acts)
        if "robot_1" in term and term["robot_1"]:
            left_at = (t_before, penv.world.t)
            assert all("robot_1" in d for d in (obs, rew, term, trunc, infos))
            assert "robot_1" not in penv.agents
            assert not any(term[a] for a in penv.agents)
            break
        assert penv.world.status[1] != FAILED
    assert left_at is not None and left_at[0] < 200.0 <= left_at[1] + 1e-9
    obs, *_ = penv.step({a: 0 for a in penv.agents})
    assert "robot_1" not in obs


def _probe(world, robot, kind, target=None):
    """Start one order on a copy of the world: 'started' or 'refused' from its event log."""
    w = copy.deepcopy(world, {id(world.cave): world.cave})
    orders = Actions.none(w.n).set(robot, kind, target)
    events = w.step(orders)
    out = [e.outcome for e in events if e.robot == robot and e.outcome in ("started", "refused")]
    return out[0] if out else None


def test_masks_are_honest():
    """Masked hops and descents are refused by the World, unmasked ones started (low fuel
    makes long hops infeasible)."""
    penv = parallel_env(SMALL, team__propellant_kg=0.03)
    obs, infos = penv.reset(seed=0)
    rng = np.random.default_rng(0)
    checked = {0: 0, 1: 0}
    for _ in range(40):
        world, ob = penv.world, penv.observer
        mask, targets = ob.masks(world)
        for i in np.flatnonzero(world.free)[:2]:
            for j in (1, 3, 6, 7, sp.DESCEND):
                if j == sp.DESCEND:
                    if world.status[i] != 0:
                        continue
                    got = _probe(world, i, Act.DESCEND)
                else:
                    if not np.isfinite(targets[i, j - 1]).all():
                        assert mask[i, j] == 0
                        continue
                    got = _probe(world, i, Act.HOP, targets[i, j - 1])
                assert got == ("started" if mask[i, j] else "refused"), (i, j, mask[i])
                checked[int(mask[i, j])] += 1
        acts = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"]))) for a in penv.agents}
        obs, rew, term, trunc, infos = penv.step(acts)
        if not penv.agents:
            break
    assert checked[0] > 0 and checked[1] > 0, checked


def test_infeasible_action_is_a_reported_hold():
    penv = parallel_env(SMALL)
    obs, infos = penv.reset(seed=0)
    # On the rim a hop is infeasible (mask 0): it becomes a hold, reported in infos.
    assert infos["robot_0"]["action_mask"][1] == 0
    obs, rew, term, trunc, infos = penv.step({a: 1 for a in penv.agents})
    assert all(infos[a]["refused"] for a in infos)
    assert not penv.world.log.select(outcome="refused")
    assert len(penv.world.log.select(action="hold", outcome="started")) == len(infos)
    # Not an action of the space at all: an error, not a hold (env/validate.py).
    with pytest.raises(ConfigError, match="must be a whole number in"):
        penv.step({a: 99 for a in penv.agents})


def test_box_actions():
    penv = parallel_env(SMALL, action_type="box")
    obs, infos = penv.reset(seed=0)
    assert "action_mask" not in infos["robot_0"]
    for _ in range(60):
        if not penv.agents:
            break
        acts = {a: penv.action_space(a).sample() for a in penv.agents}
        obs, rew, term, trunc, infos = penv.step(acts)
        for a, o in obs.items():
            assert penv.observation_space(a).contains(o)
    assert penv.world.log.select(action="hop", outcome="started")


def test_dict_observation_carries_the_mask():
    penv = parallel_env(SMALL, dict_obs=True)
    obs, infos = penv.reset(seed=0)
    o = obs["robot_0"]
    assert penv.observation_space("robot_0").contains(o)
    np.testing.assert_array_equal(o["action_mask"], infos["robot_0"]["action_mask"])


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31),
    action_seed=st.integers(0, 2**31),
    propellant_kg=st.sampled_from([0.05, 0.5]),
    tick=st.sampled_from([None, 7.5]),
)
def test_observations_stay_inside_their_space(seed, action_seed, propellant_kg, tick):
    penv = parallel_env(
        SMALL,
        team__propellant_kg=propellant_kg,
        tick_s=tick,
        faults__robot_mtbf_s=2000.0,
        max_cycles=120,
    )
    obs, infos = penv.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    space = penv.observation_space("robot_0")
    while penv.agents:
        for o in obs.values():
            assert o.dtype == np.float32 and np.isfinite(o).all() and space.contains(o)
        assert penv.state_space.contains(penv.state())
        acts = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"]))) for a in penv.agents}
        obs, rew, term, trunc, infos = penv.step(acts)
        assert all(np.isfinite(r) for r in rew.values())


@pytest.mark.parametrize("policy_cls", [BucketBrigade, RandomTeam])
def test_scripted_policy_same_mission_as_run_world(policy_cls):
    penv = parallel_env(SMALL, max_cycles=10**6, mission__time_limit_s=900.0)
    template, _ = _template(penv.scenario, penv.world_options)
    ref = run_world(
        World(penv.scenario.model_copy(update={"seed": 5}), cave=template.cave), policy_cls()
    )
    penv.reset(seed=5)
    policy = policy_cls()
    policy.reset(penv.world)
    for _ in range(ref.steps):
        penv.step_world(policy.act(penv.world))
    key = lambda e: (e.t_s, e.robot, e.action, e.outcome)  # noqa: E731
    assert [key(e) for e in penv.world.log.events if e.outcome != "plan_done"] == [
        key(e) for e in ref.log.events if e.outcome != "plan_done"
    ]
    assert penv.world.delivered_fraction == ref.delivered_fraction


def test_rewards_pay_for_delivered_wall_and_split_shares():
    """With the bucket brigade, delivered wall earns the delivery term; split shares sum to the
    team reward (the sum of the weighted terms in infos)."""
    penv = parallel_env(SMALL, reward={"share": "split", "imaged": 0.0}, max_cycles=10**6)
    penv.reset(seed=0)
    policy = BucketBrigade()
    policy.reset(penv.world)
    delivered = 0.0
    while penv.agents:
        obs, rew, term, trunc, infos = penv.step_world(policy.act(penv.world))
        info = next(iter(infos.values()))
        team = sum(v for k, v in info.items() if k.startswith("reward_"))
        assert sum(rew.values()) == pytest.approx(team, abs=1e-9)
        delivered += info["reward_delivered"]
    assert delivered == pytest.approx(100.0 * penv.world.delivered_fraction, rel=1e-9)
    assert penv.world.delivered_fraction > 0.0
