"""Mapping figures are written whole, atomically, and refuse unknown file types."""

from __future__ import annotations

from pathlib import Path

import pytest

from caveswarm.errors import ConfigError
from caveswarm.viz.mapping_figures import FIGURES, figure10_resolution_vs_depth


def test_figure10_and_registry(tmp_path: Path) -> None:
    out = figure10_resolution_vs_depth(tmp_path / "fig10.svg")
    assert out.read_text().lstrip().startswith("<?xml")
    assert set(FIGURES) == {
        "table4_map_time",
        "fig10_resolution_vs_depth",
        "coverage_unrolled_wall",
    }
    FIGURES["table4_map_time"](tmp_path / "t4.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig10.svg", "t4.png"]


def test_unknown_type_and_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        figure10_resolution_vs_depth(tmp_path / "fig.docx")
    with pytest.raises(ConfigError):
        figure10_resolution_vs_depth(tmp_path / "no" / "fig.png")
    assert list(tmp_path.iterdir()) == []
