"""PettingZoo 1.27's own checks on every named variant.

`bombardment_test` is not run: it is broken upstream in PettingZoo 1.27. It stores the return
value of `AECEnv.step` (always None by the AEC API) as the next observation and then asserts
that None is inside the observation space, so it fails on any conforming environment.
`parallel_seed_test` compares only one step in 1.27; our full-episode determinism test is
`test_semantics.py::test_full_episode_determinism`.
"""

from __future__ import annotations

import types
import warnings
from functools import partial

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

from caveswarm.env import VARIANTS, env, make, parallel_env, registered_ids

# Few cycles: a World step costs milliseconds (hop planning and ray casts), not microseconds.
CYCLES = 12
SMALL_VARIANT = "straight_60m_5"


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_parallel_api(variant):
    parallel_api_test(parallel_env(variant, max_cycles=CYCLES), num_cycles=CYCLES)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_aec_api(variant):
    api_test(env(variant, max_cycles=CYCLES), num_cycles=CYCLES)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_seed(variant):
    seed_test(partial(env, variant, max_cycles=CYCLES), num_cycles=CYCLES)
    parallel_seed_test(partial(parallel_env, variant, max_cycles=CYCLES), num_cycles=CYCLES)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_max_cycles(variant):
    mod = types.SimpleNamespace(
        parallel_env=partial(parallel_env, variant), env=partial(env, variant)
    )
    max_cycles_test(mod)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_render(variant):
    render_test(partial(env, variant, max_cycles=CYCLES))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_state(variant):
    state_test(
        env(variant, max_cycles=CYCLES), parallel_env(variant, max_cycles=CYCLES), num_cycles=3
    )


def test_spaces_are_stable_objects():
    penv = parallel_env("straight_60m_5")
    a = penv.possible_agents[0]
    assert penv.observation_space(a) is penv.observation_space(a)
    assert penv.action_space(a) is penv.action_space(a)
    assert penv.metadata["is_parallelizable"] and penv.metadata["render_fps"] > 0


def test_registry():
    import pettingzoo

    for env_id in registered_ids():
        assert env_id in pettingzoo.parallel_registry and env_id in pettingzoo.aec_registry
    penv = pettingzoo.make("parallel", "caveswarm/straight_60m_5-v0", max_cycles=7)
    assert penv.max_cycles == 7
    assert isinstance(pettingzoo.make("aec", "caveswarm/straight_60m_5-v0"), pettingzoo.AECEnv)
    assert make("caveswarm/straight_60m_5-v0").possible_agents == penv.possible_agents


def test_rgb_and_ansi_frames():
    penv = parallel_env("straight_60m_5", render_mode="rgb_array")
    penv.reset(seed=0)
    img = penv.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    penv = parallel_env("straight_60m_5", render_mode="ansi")
    penv.reset(seed=0)
    assert len(penv.render().splitlines()) == 1 + len(penv.possible_agents)


@pytest.mark.parametrize(
    "kw", [{"dict_obs": True}, {"action_type": "box"}, {"tick_s": 20.0}, {"exact_masks": False}]
)
def test_api_with_options(kw):
    parallel_api_test(parallel_env(SMALL_VARIANT, max_cycles=CYCLES, **kw), num_cycles=CYCLES)
    api_test(env(SMALL_VARIANT, max_cycles=CYCLES, **kw), num_cycles=CYCLES)
