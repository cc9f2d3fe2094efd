"""Helpers for the sweep tests: the CLI as a subprocess, with the test run functions importable."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent


def sweep_env() -> dict[str, str]:
    """The environment for sweep subprocesses: this folder importable (the test run functions)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), str(REPO), env.get("PYTHONPATH", "")])
    return env


def cli_module() -> str:
    """The main CLI once `sweep` is registered in it, else the sweep commands' own entry."""
    from caveswarm import cli

    return "caveswarm.cli" if "sweep" in cli.cli.commands else "caveswarm.cli_sweep"


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 120.0):
    return subprocess.run(
        [sys.executable, "-m", cli_module(), *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=sweep_env(),
        timeout=timeout,
    )
