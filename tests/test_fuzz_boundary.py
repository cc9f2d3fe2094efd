"""The boundary, fuzzed (hypothesis): bad CLI calls, scenario files, sweep files and env inputs.

The contract for every bad call: exit status 2, one line on stderr, no traceback, no usage
block, and nothing left in the folder it ran in. For the env: a `ConfigError` of one line,
or (a valid input) a step. Bounded: a few hundred examples, derandomized (the same examples
every run), so the suite stays fast and the test cannot flake. The campaign of thousands of
inputs is scripts/fuzz_boundary.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from tests import fuzz_cases as fc
from tests.cli_contract import call, files_under

FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _contract(tmp_path, argv):
    before = files_under(tmp_path)
    res = call(*argv, cwd=tmp_path)
    res.assert_refused()
    assert "Usage:" not in res.err
    assert files_under(tmp_path) == before, argv


@pytest.fixture
def folder(tmp_path_factory):
    def make():
        f = tmp_path_factory.mktemp("call")
        fc.setup_folder(f)
        return f

    return make


@FUZZ
@given(st.data())
def test_fuzz_cli_calls(folder, data):
    argv = fc.cli_call(fc.HypothesisSource(data))
    _contract(folder(), argv)


@FUZZ
@given(st.data())
def test_fuzz_scenario_files(folder, data):
    src = fc.HypothesisSource(data)
    f = folder()
    (f / "s.toml").write_bytes(fc.encode(fc.scenario_text(src, ITEMS), src))
    _contract(f, ["simulate", "s.toml", "--quiet", "--no-animation"])


@FUZZ
@given(st.data())
def test_fuzz_sweep_files(folder, data):
    src = fc.HypothesisSource(data)
    f = folder()
    (f / "w.toml").write_bytes(fc.encode(fc.sweep_text(src), src))
    _contract(f, ["sweep", "w.toml", "--db", "w.db", "--quiet"])


ITEMS = fc.base_scenario_items()

# --- the env ---------------------------------------------------------------------------------
_NUMBERS = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=True),
    st.text(max_size=4), st.lists(st.integers(-3, 12), max_size=4),
)  # fmt: skip


@pytest.fixture(scope="module")
def envs():
    from caveswarm.env import parallel_env

    d, b = parallel_env("straight_60m_5"), parallel_env("straight_60m_5", action_type="box")
    d.reset(seed=0)
    b.reset(seed=0)
    return d, b


def _one_line(exc: ConfigError) -> None:
    assert "\n" not in str(exc) and str(exc).startswith(exc.field)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(kw=st.dictionaries(st.sampled_from(["tick_s", "hold_s", "max_cycles", "reward",
                                           "world_options", "overrides"]),
                          _NUMBERS, min_size=1, max_size=3))  # fmt: skip
def test_fuzz_env_options(kw):
    from caveswarm.env import parallel_env

    try:
        env = parallel_env("straight_60m_5", **kw)
    except ConfigError as exc:
        _one_line(exc)
        return
    env.reset(seed=0)  # accepted options make an env that runs
    env.step({a: 0 for a in env.agents})
    assert math.isfinite(env.world.t)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=_NUMBERS, actions=st.dictionaries(
    st.one_of(st.sampled_from(["robot_0", "robot_1", "robot_2"]), st.text(max_size=8)),
    st.one_of(_NUMBERS, st.lists(st.floats(allow_nan=True), min_size=1, max_size=4).map(np.array)),
    max_size=3), box=st.booleans())  # fmt: skip
def test_fuzz_env_reset_and_step(envs, seed, actions, box):
    env = envs[int(box)]
    try:
        env.reset(seed=seed)
    except ConfigError as exc:
        _one_line(exc)
        env.reset(seed=0)
    try:
        obs, rew, term, trunc, infos = env.step(actions)
    except ConfigError as exc:
        _one_line(exc)
        return
    for a, o in obs.items():
        assert env.observation_space(a).contains(o)
        assert np.isfinite(rew[a]) and all(np.isfinite(v).all() for v in infos[a].values())
