"""The Parallel env says who decides: `needs_decision` in infos, and a non-hold order to a busy
robot reported as refused (not dropped silently)."""

from __future__ import annotations

import numpy as np

from caveswarm.env import parallel_env
from caveswarm.env import spaces as sp

SMALL = "straight_60m_5"


def test_needs_decision_is_free_with_a_choice_and_busy_orders_are_refused():
    penv = parallel_env(SMALL)
    obs, infos = penv.reset(seed=3)
    rng = np.random.default_rng(0)
    seen_busy_refused = seen_decision = 0
    for _ in range(150):
        if not penv.agents:
            break
        free = penv.world.free.copy()
        idx = penv.agent_index
        for a in penv.agents:
            mask = infos[a]["action_mask"]
            assert infos[a]["needs_decision"] == bool(free[idx[a]] and mask.sum() > 1)
        # Everyone gets panorama (8): feasible for a free active robot, never for a busy one.
        acts = {a: sp.PANORAMA if rng.random() < 0.5 else int(rng.integers(0, sp.N_ACTIONS))
                for a in penv.agents}  # fmt: skip
        before = {a: (bool(free[idx[a]]), infos[a]["action_mask"].copy()) for a in penv.agents}
        n_refused_world = len(penv.world.log.select(outcome="refused"))
        obs, rew, term, trunc, infos = penv.step(acts)
        for a, act in acts.items():
            was_free, mask = before[a]
            expect = not mask[act]  # outside the mask: for a busy robot, anything but hold
            assert infos[a]["refused"] == expect, (a, act, was_free, mask)
            if not was_free and act != sp.HOLD:
                seen_busy_refused += 1
            seen_decision += was_free and mask.sum() > 1
        # Refused choices never reach the World (it refuses nothing it is sent).
        assert len(penv.world.log.select(outcome="refused")) == n_refused_world
    assert seen_busy_refused > 0 and seen_decision > 0


def test_needs_decision_box_actions_and_episode_end():
    penv = parallel_env(SMALL, action_type="box", max_cycles=5)
    obs, infos = penv.reset(seed=0)
    assert all(infos[a]["needs_decision"] for a in infos)  # all free at the start
    for _ in range(5):
        busy = {a for a in penv.agents if not penv.world.free[penv.agent_index[a]]}
        obs, rew, term, trunc, infos = penv.step(
            {a: np.array([0.0, 0.0, 1.0]) for a in penv.agents}
        )
        for a in busy:
            assert infos[a]["refused"]  # a scan order to a busy robot
    assert not any(infos[a]["needs_decision"] for a in infos)  # truncated: nobody decides
