"""A wheel built from the checkout works where the checkout is not: in a fresh venv it builds
every env variant and simulates every shipped scenario by name (the scenarios are package data).

Slow (about 3-5 minutes on a loaded 2-core machine: most of it is pip installing numpy, scipy,
numba and matplotlib into the new venv from the local index)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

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


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, f"{cmd}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.mark.slow
def test_wheel_in_fresh_venv_builds_every_variant_and_simulates_every_scenario(tmp_path):
    # Build from a copy of the checkout, so no build/ or egg-info lands in it.
    src = tmp_path / "src"
    skip = (".git", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "out", "results")
    shutil.copytree(REPO, src, symlinks=True, ignore=shutil.ignore_patterns(*skip))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
          "-w", str(dist), str(src)], tmp_path, env)  # fmt: skip
    (wheel,) = dist.glob("caveswarm-*.whl")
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
