"""Procedural lava tubes: `CaveSpec` and presets, `generate(spec, seed) -> Cave`, save and load."""

from caveswarm.cave.cave import Cave, load_cave
from caveswarm.cave.centerline import Passage
from caveswarm.cave.generate import generate
from caveswarm.cave.spec import PRESETS, CaveSpec, preset

__all__ = ["PRESETS", "Cave", "CaveSpec", "Passage", "generate", "load_cave", "preset"]
