"""Reports from a small real database: grouped tables, replicates as mean and spread, Table 4."""

from __future__ import annotations

import csv
import io
import json
import statistics

import pytest
from sweep_helpers import run_cli

from caveswarm.errors import ConfigError
from caveswarm.sweep import report
from caveswarm.sweep.figures import standard_figures
from caveswarm.sweep.grid import sweep_from_dict
from caveswarm.sweep.runner import run_sweep
from caveswarm.sweep.store import Store


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    """2 lengths x 3 resolutions x 3 seeds of the fragile model: 80 mm^2/px runs fail."""
    path = tmp_path_factory.mktemp("report") / "small.db"
    sweep = sweep_from_dict(
        {
            "run": "sweep_runfns:fragile_table4",
            "base": "paper_250m",
            "seeds": 3,
            "metrics": ["time_s", "robots", "outcome"],
            "vary": {"cave.length_m": [250, 500], "mission.resolution_mm2_per_px": [5, 30, 80]},
        },
        name="small",
    )
    run_sweep(sweep, path, workers=2, progress=False)
    return path


def records(db):
    with Store(db) as store:
        return store.runs()


def test_groups_summarise_replicates_as_mean_and_spread(db):
    rows = report.group_rows(
        records(db), ["cave.length_m", "mission.resolution_mm2_per_px"], ["time_s", "outcome"]
    )
    assert [(r["cave.length_m"], r["mission.resolution_mm2_per_px"]) for r in rows] == [
        (250, 5),
        (250, 30),
        (250, 80),
        (500, 5),
        (500, 30),
        (500, 80),
    ]  # sweep order
    for row in rows:
        mine = [
            r.metrics["time_s"]
            for r in records(db)
            if r.status == "ok"
            and r.params["cave.length_m"] == row["cave.length_m"]
            and r.params["mission.resolution_mm2_per_px"] == row["mission.resolution_mm2_per_px"]
        ]
        if row["mission.resolution_mm2_per_px"] == 80:
            assert (row["n_ok"], row["n_failed"], row["time_s"].n) == (0, 3, 0)
            assert row["time_s"].text() == "-"
            continue
        s = row["time_s"]
        assert (row["n_ok"], row["n_failed"], s.n) == (3, 0, 3)
        assert s.mean == pytest.approx(statistics.fmean(mine))
        assert s.std == pytest.approx(statistics.stdev(mine)) and s.std > 0
        assert (s.min, s.max) == (min(mine), max(mine))
        assert row["outcome"].counts == {"analytic": 3}


def test_coarser_grouping_pools_the_rest(db):
    rows = report.group_rows(records(db), ["cave.length_m"], ["robots"])
    assert [(r["cave.length_m"], r["n_ok"], r["n_failed"]) for r in rows] == [
        (250, 6, 3),
        (500, 6, 3),
    ]
    assert [r["robots"].mean for r in rows] == [11, 11]  # the base fixes team.n_robots = 11
    # Group by a scenario field the sweep did not vary, and by seed.
    rows = report.group_rows(records(db), ["radio.range_m", "seed"], ["time_s"])
    assert [(r["radio.range_m"], r["seed"], r["n_ok"]) for r in rows] == [
        (30.0, s, 4) for s in range(3)
    ]


def test_markdown_csv_and_json_carry_the_same_numbers(db):
    md = report.table(db, metrics=["time"], group_by=["mission.resolution_mm2_per_px"])
    lines = md.strip().splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == [
        "mission.resolution_mm2_per_px",
        "n_ok",
        "n_failed",
        "time_s",
    ]
    assert len(lines) == 2 + 3 and "±" in lines[2] and lines[4].split("|")[4].strip() == "-"
    rows = list(
        csv.DictReader(
            io.StringIO(report.table(db, ["time_s", "outcome"], ["cave.length_m"], fmt="csv"))
        )
    )
    data = json.loads(report.table(db, ["time_s", "outcome"], ["cave.length_m"], fmt="json"))
    assert [r["cave.length_m"] for r in rows] == ["250", "500"]
    for r, d in zip(rows, data, strict=True):
        assert float(r["time_s_mean"]) == pytest.approx(d["time_s"]["mean"])
        assert float(r["time_s_std"]) == pytest.approx(d["time_s"]["std"])
        assert int(r["time_s_n"]) == d["time_s"]["n"] == 6
        assert r["outcome"] == "analytic" and d["outcome"]["counts"] == {"analytic": 6}
        assert int(r["n_failed"]) == d["n_failed"] == 3
    # Defaults: the sweep's parameters and metrics.
    default = json.loads(report.table(db, fmt="json"))
    assert len(default) == 6 and set(default[0]) == {
        "cave.length_m",
        "mission.resolution_mm2_per_px",
        "n_ok",
        "n_failed",
        "time_s",
        "robots",
        "outcome",
    }


def test_table4_layout_puts_the_paper_beside_the_sweep(db):
    rows, columns = report.table4_rows(records(db))
    assert columns == [
        "resolution (mm^2/px)",
        "250 m sim (min)",
        "250 m paper",
        "500 m sim (min)",
        "500 m paper",
    ]
    assert [r["resolution (mm^2/px)"] for r in rows] == ["robots", "5", "30", "80"]
    assert (rows[0]["250 m paper"], rows[0]["500 m paper"]) == (11, 19)
    assert (rows[1]["250 m paper"], rows[2]["500 m paper"], rows[3]["500 m paper"]) == (83, 76, 54)
    # The fit behind the model is within 1.2 min of the paper; seeded settling adds ~5 s/stop.
    assert rows[1]["250 m sim (min)"].mean == pytest.approx(83.06 + 5 * 64 / 60, abs=3.0)
    assert rows[3]["250 m sim (min)"].n == 0


def test_unknown_names_are_config_errors(db, tmp_path):
    for kwargs, field in [
        ({"group_by": ["cave.colour"]}, "--group-by"),
        ({"metrics": ["fuel_used_kg"]}, "--table"),
        ({"fmt": "xlsx"}, "--format"),
    ]:
        with pytest.raises(ConfigError) as err:
            report.table(db, **kwargs)
        assert err.value.field == field
    with pytest.raises(ConfigError) as err:
        report.table(tmp_path / "none.db")
    assert err.value.field == "results"


def test_plot_and_table_files_are_written_whole(db, tmp_path):
    names = standard_figures(db, tmp_path / "fig.png")
    assert names == ["map_time"]
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]  # no temporary left
    out = run_cli(
        "report",
        str(db),
        "--table",
        "table4",
        "-o",
        str(tmp_path / "t4.md"),
        "--plot",
        str(tmp_path / "t4.svg"),
        "--failures",
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "t4.md").read_text().startswith("| resolution (mm^2/px) |")
    assert (tmp_path / "t4.svg").read_text().lstrip().startswith("<?xml")
    assert out.stdout.count("ValueError: resolution 80.0") == 6
    bad = run_cli("report", str(db), "--plot", str(tmp_path / "no" / "fig.png"))
    assert bad.returncode == 2 and bad.stderr.startswith("caveswarm: error: --plot = ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png", "t4.md", "t4.svg"]


def test_the_figures_drawn_are_the_ones_the_sweep_can_feed(tmp_path):
    sweep = sweep_from_dict(
        {
            "run": "caveswarm.sweep.analytic:table4_model",
            "base": {"file": "paper_250m", "team": {"n_robots": "auto"}},
            "vary": {"radio.range_m": [10.0, 30.0]},
            "zip": {"faults.losses": [[], [{"robot": 1, "t_s": 60.0}]]},
        }
    )
    run_sweep(sweep, tmp_path / "r.db", workers=1, progress=False)
    names = standard_figures(tmp_path / "r.db", tmp_path / "f.pdf")
    assert names == ["robots_vs_range", "failures"]
    assert (tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    propellants = sweep_from_dict(
        {
            "run": "caveswarm.sweep.analytic:table4_model",
            "vary": {"team.propellant": ["H2O2", "hydrazine"]},
        }
    )
    run_sweep(propellants, tmp_path / "p.db", workers=1, progress=False)
    assert standard_figures(tmp_path / "p.db", tmp_path / "p.png") == ["overview"]
