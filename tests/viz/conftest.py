"""Fixtures of the viewer's browser tests: Debian's headless Chromium and a folder for the
screenshots they save (printed at the end of the run)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from caveswarm.viz.headless import Browser, find_chromium

_ARTIFACTS: list[Path] = []


@pytest.fixture(scope="session")
def artifacts(tmp_path_factory) -> Path:
    """Where screenshots go: $CAVESWARM_TEST_ARTIFACTS, or a folder under pytest's basetemp."""
    root = os.environ.get("CAVESWARM_TEST_ARTIFACTS")
    path = Path(root) if root else tmp_path_factory.getbasetemp() / "artifacts"
    path = path / "viewer"
    path.mkdir(parents=True, exist_ok=True)
    _ARTIFACTS.append(path)
    return path


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium (software WebGL, offline). Skips only where none is installed,
    and fails there instead when CAVESWARM_REQUIRE_BROWSER=1 (set by .ci/run, so that CI can
    never pass the viewer's tests by skipping them)."""
    if find_chromium() is None:
        why = "Debian's chromium is not installed (apt-get install chromium; .ci/run does)"
        if os.environ.get("CAVESWARM_REQUIRE_BROWSER") == "1":
            pytest.fail(why + ", and CAVESWARM_REQUIRE_BROWSER=1 requires it")
        pytest.skip(why)
    with Browser(width=1280, height=800) as b:
        yield b


def pytest_terminal_summary(terminalreporter) -> None:
    for path in _ARTIFACTS:
        shots = sorted(path.glob("*.png"))
        if shots:
            terminalreporter.write_line(f"viewer screenshots ({len(shots)}): {path}")
