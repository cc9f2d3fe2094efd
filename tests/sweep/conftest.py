"""Fixtures for the sweep tests."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest


@pytest.fixture
def write_sweep(tmp_path):
    """write_sweep(text, name="s") -> path of a sweep file in tmp_path."""

    def write(text: str, name: str = "s") -> Path:
        path = tmp_path / f"{name}.toml"
        path.write_text(textwrap.dedent(text))
        return path

    return write
