"""experiments/table4_fuel.py on a tiny case: the CSV, the resume, the markdown, bad input."""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "experiments" / "table4_fuel.py"


def _script():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("table4_fuel", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_heavier_load_keeps_the_wet_mass() -> None:
    fuel = _script()
    from caveswarm.missions.table4 import cell_scenario
    from caveswarm.physics.body import MassBudget

    assert fuel.load_overrides("paper", 0.5) == {}
    sc = cell_scenario(250.0, 80.0, overrides=fuel.load_overrides("moon_marius", 1.22))
    assert sc.cave.preset == "moon_marius" and sc.team.propellant_kg == 1.22
    heavy, table1 = MassBudget(**sc.team.budget), MassBudget()
    assert heavy.propulsion_kg - heavy.propulsion_hardware_kg == pytest.approx(1.22)
    wet = [sum(getattr(b, f) for f in ("electronics_kg", "power_kg", "camera_kg",
                                       "propulsion_kg", "adcs_kg", "payload_kg"))
           for b in (heavy, table1)]  # fmt: skip
    assert wet[0] == pytest.approx(wet[1])


def test_tiny_table_beyond_reach_resumes_and_renders(tmp_path: Path) -> None:
    """1 km in the paper's tube at 0.3 and 0.5 kg: beyond one robot's reach at both (the
    planner's bound, no mission run; one process, one cave); a second run reuses the rows."""
    out, md = tmp_path / "fuel.csv", tmp_path / "fuel.md"
    fuel = _script()
    argv = ["--lengths", "1km", "--resolutions", "80", "--loads", "0.5,0.3", "--presets",
            "paper", "--workers", "1", "--out", str(out), "--markdown", str(md)]  # fmt: skip
    assert fuel.main(argv) == 0
    rows = _rows(out)
    assert sorted((r["length_m"], r["propellant_kg"]) for r in rows) == [
        ("1000.0", "0.3"),
        ("1000.0", "0.5"),
    ]
    rows.sort(key=lambda r: float(r["propellant_kg"]))
    for r in rows:
        assert r["robots"] == "" and r["trials"] == "[]" and "propellant reaches" in r["reason"]
        assert float(r["reach_m"]) < float(r["need_m"])
    assert float(rows[0]["reach_m"]) < float(rows[1]["reach_m"])  # more propellant, farther
    text = md.read_text()
    assert "| paper | 1 km | 80 | 36 | none (reach) | - | none (reach) | - |" in text
    before = out.read_text()
    assert fuel.main(argv) == 0  # every cell is in the CSV: nothing runs, nothing is added
    assert out.read_text() == before and md.read_text() == text


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--loads", "0.5,-1"], "--loads"),
        (["--presets", "paper,venus"], "--presets"),
        (["--lengths", "two"], "--lengths"),
        (["--workers", "0"], "--workers"),
        (["--out", "table.txt"], "--out"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, tmp_path: Path, capsys, needle) -> None:
    fuel = _script()
    assert fuel.main(["--out", str(tmp_path / "t.csv"), *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_bad_input_from_the_shell_exits_2_without_traceback(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(SCRIPT), "--loads", "heavy", "--out",
                          str(tmp_path / "t.csv")], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)  # fmt: skip
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.strip().splitlines() == [
        "error: --loads = 'heavy': comma-separated loads in (0, 2] kg"
    ]
