"""Helpers for the tests that install caveswarm from a wheel: build one from a copy of the
checkout (so no build/ or egg-info lands in it) and run commands outside the checkout."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def clean_env() -> dict[str, str]:
    """This process's environment without what would import the checkout instead."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return env


def run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env or clean_env(), capture_output=True, text=True,
                          timeout=3600)  # fmt: skip
    assert proc.returncode == 0, f"{cmd}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def build_wheel(tmp_path: Path) -> Path:
    """A caveswarm wheel built from a copy of the checkout, in `tmp_path/dist`."""
    src = tmp_path / "src"
    skip = (".git", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "out", "results")
    shutil.copytree(REPO, src, symlinks=True, ignore=shutil.ignore_patterns(*skip))
    dist = tmp_path / "dist"
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(dist), str(src)], tmp_path)  # fmt: skip
    (wheel,) = dist.glob("caveswarm-*.whl")
    return wheel
