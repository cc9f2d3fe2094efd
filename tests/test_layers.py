"""The layers of docs/architecture.md, checked on the source: every `import caveswarm...`
(at the top of a module or inside a function) goes to a lower layer or stays in its own
package, and viz reaches the radio only through the simulation."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "caveswarm"

# Rank of each top-level module or package: an import must go to a lower rank, or stay in the
# same unit. Units that share a rank may not import each other.
LAYERS: dict[str, int] = {
    "caveswarm": 0,  # the package itself: __version__
    "errors": 0,
    "atomic": 1,
    "inputs": 1,
    "outputs": 2,
    "cave": 3,
    "physics": 4,
    "radio": 4,
    "navigation": 4,
    "mapping": 5,  # cameras and coverage use the robot's body (physics)
    "config": 6,
    "sim": 7,
    "policies": 8,
    "env": 8,
    "sweep": 8,
    "viz": 8,
    "missions": 9,  # runs policies; `plan` uses sweep.runner's process pool
    "cli": 10,
    "__main__": 11,
}
# Units that form one layer and may import each other: the scenario schema and its checks,
# the command and its per-layer subcommands.
GROUPS = {"scenario_checks": "config", **{p.stem: "cli" for p in PACKAGE.glob("cli_*.py")}}


def _unit(module: str) -> str:
    parts = module.split(".")
    name = parts[1] if len(parts) > 1 else parts[0]
    return GROUPS.get(name, name)


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out += [(node.lineno, n) for n in names if n.split(".")[0] == "caveswarm"]
    return out


def _modules() -> list[tuple[Path, str]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((path, _unit(".".join(parts))))
    return out


def test_every_unit_has_a_layer():
    units = {u for _, u in _modules()}
    assert units - set(LAYERS) == set(), "give the new module a layer here and in the docs"


def test_imports_go_down_the_layers():
    bad = []
    for path, unit in _modules():
        for line, module in _imports(path):
            dst = _unit(module)
            if dst != unit and LAYERS[dst] >= LAYERS[unit]:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} ({unit}) imports {module}")
    assert bad == []


@pytest.mark.parametrize("pkg", ["viz"])
def test_viz_draws_and_leaves_the_radio_and_the_accounting_to_the_simulation(pkg):
    for path in sorted((PACKAGE / pkg).glob("*.py")):
        text = path.read_text()
        assert not [m for _, m in _imports(path) if m.startswith("caveswarm.radio")], path
        # no link model built here, and no delivery accounting replayed from messages
        for word in ("make_link_model", "link_model", ".messages", "_msg_received"):
            assert word not in text, (path.name, word)


def test_the_checker_sees_a_violation(tmp_path):
    """The rule is not vacuous: a cave module importing the simulation is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from caveswarm.sim.world import World\n")
    ((line, module),) = _imports(bad)
    assert line == 2 and LAYERS[_unit(module)] >= LAYERS["cave"]
