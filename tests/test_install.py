"""A wheel built from the checkout works where the checkout is not: in a fresh venv it builds
every env variant and simulates every shipped scenario by name (the scenarios are package data).

Slow (about 3-5 minutes on a loaded 2-core machine: most of it is pip installing numpy, scipy,
numba and matplotlib into the new venv from the local index)."""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

import pytest

from tests.wheel_util import REPO, build_wheel, clean_env
from tests.wheel_util import run as _run

# Runs inside the new venv, from a folder that is not the checkout.
_CHECK = """
import sys, caveswarm
from pathlib import Path
from caveswarm.config import SCENARIO_DIR
from caveswarm.env import VARIANTS, parallel_env
prefix = Path(sys.prefix).resolve()
assert Path(caveswarm.__file__).resolve().is_relative_to(prefix), caveswarm.__file__
assert SCENARIO_DIR.resolve().is_relative_to(prefix), SCENARIO_DIR
for v in VARIANTS:
    env = parallel_env(v)
    obs, infos = env.reset(seed=1)
    obs, rew, term, trunc, infos = env.step({a: 0 for a in env.agents})
    assert obs and set(obs) <= set(env.possible_agents), v
    print("variant", v, len(env.possible_agents))
print("scenarios", " ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))))
"""


@pytest.mark.slow
def test_wheel_in_fresh_venv_builds_every_variant_and_simulates_every_scenario(tmp_path):
    wheel = build_wheel(tmp_path)
    env = clean_env()
    shipped = sorted(p.name for p in (REPO / "scenarios").glob("*.toml"))
    with zipfile.ZipFile(wheel) as zf:
        in_wheel = sorted(
            Path(n).name for n in zf.namelist() if n.startswith("caveswarm/scenarios/")
        )
    assert in_wheel == shipped

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    py, exe = venv / "bin" / "python", venv / "bin" / "caveswarm"
    _run([str(py), "-m", "pip", "install", "-q", str(wheel)], tmp_path, env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    out = _run([str(py), "-c", _CHECK], work, env)
    from caveswarm.env import VARIANTS

    for v in VARIANTS:
        assert f"variant {v} " in out
    names = out.split("scenarios ", 1)[1].split()
    assert names == [Path(s).stem for s in shipped]
    for name in names:  # by name, as a user types it; a short mission keeps the test short
        summary = _run([str(exe), "simulate", name, "--quiet", "--no-animation",
                        "--set", "mission.time_limit_s=120"], work, env)  # fmt: skip
        assert "fuel used" in summary, summary
