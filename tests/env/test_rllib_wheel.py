"""RLlib PPO trains on the caveswarm env installed from a wheel, in a venv of its own.

ray[rllib] pins gymnasium (1.2.2 for ray 2.61), so RLlib does not share the `rl` extra's
environment: the venv (`CAVESWARM_RLLIB_VENV`, default ~/.cache/caveswarm/rllib-venv) gets
`torch==2.13.0` and the wheel's `rllib` extra the first time (several minutes), and the freshly
built wheel every run. Then experiments/train_rllib.py runs from outside the checkout, so the
env runners import caveswarm from the wheel, not from the repository. Slow."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from tests.wheel_util import REPO, build_wheel, run


@pytest.mark.slow
def test_rllib_ppo_trains_from_an_installed_wheel(tmp_path):
    venv = Path(os.environ.get("CAVESWARM_RLLIB_VENV",
                               Path.home() / ".cache" / "caveswarm" / "rllib-venv"))  # fmt: skip
    wheel = build_wheel(tmp_path)
    py = venv / "bin" / "python"
    if not py.exists():
        run([sys.executable, "-m", "venv", str(venv)], tmp_path)
        run([str(py), "-m", "pip", "install", "-q", "torch==2.13.0"], tmp_path)
    run([str(py), "-m", "pip", "install", "-q", f"{wheel}[rllib]"], tmp_path)
    run([str(py), "-m", "pip", "install", "-q", "--force-reinstall", "--no-deps", str(wheel)],
        tmp_path)  # fmt: skip
    out = run([str(py), str(REPO / "experiments" / "train_rllib.py"), "--iterations", "2"],
              tmp_path)  # fmt: skip
    lines = [json.loads(s) for s in out.splitlines() if s.startswith("{")]
    assert [x["iteration"] for x in lines] == [1, 2]
    assert lines[-1]["env_steps"] > lines[0]["env_steps"] > 0
