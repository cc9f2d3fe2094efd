"""Reports from a results database: grouped tables (markdown, csv, json) and standard figures.

Replicates (runs that differ only in seed) are summarised as mean and spread (sample standard
deviation) over the runs that finished; failed runs are counted, never averaged. Groups appear
in sweep order. Figures use matplotlib's Agg backend; every file is written to a temporary name
and renamed, so a failure never leaves half a file.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from caveswarm.cave.spec import CaveSpec
from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.sweep.store import RunRecord, Store

FORMATS = ("markdown", "csv", "json")
ALIASES = {"time": "time_s", "coverage": "delivered_fraction"}
TABLE4 = "table4"
LENGTH = "cave.length_m"
RESOLUTION = "mission.resolution_mm2_per_px"


@dataclass(frozen=True)
class Stat:
    """Summary of one metric over a group's finished runs (numbers, or counts of strings)."""

    n: int
    mean: float | None = None
    std: float | None = None
    min: float | None = None
    max: float | None = None
    counts: dict[str, int] | None = None

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"n": self.n}
        if self.counts is not None:
            out["counts"] = self.counts
        else:
            out.update(mean=self.mean, std=self.std, min=self.min, max=self.max)
        return out

    def text(self) -> str:
        if self.n == 0:
            return "-"
        if self.counts is not None:
            value, k = Counter(self.counts).most_common(1)[0]
            return value if k == self.n else f"{value} ({k}/{self.n})"
        if self.std is None:
            return _num(self.mean)
        return f"{_num(self.mean)} ± {_num(self.std)}"


def load(db: str | Path) -> tuple[dict[str, Any], list[RunRecord]]:
    """The sweep's meta data and every stored run."""
    with Store(db, readonly=True) as store:
        return store.meta(), store.runs()


def lookup(record: RunRecord, dotted: str) -> Any:
    """A run's value of a parameter or of any resolved scenario field (``cave.width_m``)."""
    if dotted in record.params:
        return record.params[dotted]
    if dotted == "seed":
        return record.seed
    node: Any = record.scenario
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            node = _missing
            break
        node = node[key]
    if node is not _missing:
        return node
    if dotted.startswith("cave."):  # a preset's value that the scenario did not override
        spec = _cave_spec(record)
        name = dotted.removeprefix("cave.")
        if hasattr(spec, name):
            return getattr(spec, name)
    raise KeyError(dotted)


_missing = object()
_SPECS: dict[str, CaveSpec] = {}


def _cave_spec(record: RunRecord) -> CaveSpec:
    # The run key is a hash of the scenario, so it keys the cave spec too (in any database).
    if record.key not in _SPECS:
        _SPECS[record.key] = Scenario.from_dict(record.scenario).cave.spec()
    return _SPECS[record.key]


def stat(values: Sequence[Any]) -> Stat:
    """Mean, spread (sample standard deviation), min and max of numbers; counts of strings.

    The spread is left out (None) for one value, or when a value is not finite (an infinite
    time: a mission that never finished; the mean then says so)."""
    if not values:
        return Stat(n=0)
    if all(isinstance(v, str) for v in values):
        return Stat(n=len(values), counts=dict(Counter(values)))
    nums = [float(v) for v in values if isinstance(v, int | float)]
    if not nums:
        return Stat(n=len(values), counts=dict(Counter(json.dumps(v) for v in values)))
    mean = statistics.fmean(nums)
    std = statistics.stdev(nums) if len(nums) > 1 and all(map(math.isfinite, nums)) else None
    return Stat(n=len(nums), mean=mean, std=std, min=min(nums), max=max(nums))


def default_group_by(meta: dict[str, Any], records: list[RunRecord]) -> list[str]:
    """The sweep's own parameters (grid and zip), in file order."""
    sweep = meta.get("sweep") or {}
    names = list(sweep.get("vary") or {})
    for group in sweep.get("zip") or []:
        names.extend(group)
    if not names:
        names = sorted({k for r in records for k in r.params})
    return names


def default_metrics(meta: dict[str, Any], records: list[RunRecord]) -> list[str]:
    """The sweep's recorded metrics, or every scalar metric the finished runs returned."""
    listed = (meta.get("sweep") or {}).get("metrics")
    if listed:
        return list(listed)
    names: dict[str, None] = {}
    for r in records:
        for k, v in r.metrics.items():
            if v is None or isinstance(v, bool | int | float | str):
                names.setdefault(k)
    return list(names)


def group_rows(
    records: list[RunRecord], group_by: list[str], metrics: list[str]
) -> list[dict[str, Any]]:
    """One row per distinct combination of `group_by` values, in sweep order.

    Each row: the group values, ``n_ok``, ``n_failed`` and a `Stat` per metric.
    """
    for name in group_by:
        try:
            if records:
                lookup(records[0], name)
        except KeyError:
            known = sorted({k for r in records for k in r.params} | {"seed"})
            raise ConfigError(
                "--group-by",
                name,
                f"must be a parameter of the sweep ({', '.join(known)}) or a scenario field",
            ) from None
    groups: dict[str, list[RunRecord]] = {}
    values: dict[str, list[Any]] = {}
    for r in records:
        vals = [lookup(r, g) for g in group_by]
        gkey = json.dumps(vals, sort_keys=True, default=str)
        groups.setdefault(gkey, []).append(r)
        values.setdefault(gkey, vals)
    rows = []
    for gkey, members in groups.items():
        ok = [r for r in members if r.status == "ok"]
        row: dict[str, Any] = dict(zip(group_by, values[gkey], strict=True))
        row["n_ok"] = len(ok)
        row["n_failed"] = len(members) - len(ok)
        for m in metrics:
            row[m] = stat([r.metrics[m] for r in ok if m in r.metrics])
        rows.append(row)
    return rows


def check_metrics(names: list[str], records: list[RunRecord]) -> list[str]:
    """Aliases resolved; ConfigError naming a metric no stored run has."""
    out = [ALIASES.get(n, n) for n in names]
    known = {k for r in records for k in r.metrics}
    for n in out:
        if known and n not in known:
            raise ConfigError(
                "--table", n, f"no run recorded it; metrics: {', '.join(sorted(known))}"
            )
    return out


def render(rows: list[dict[str, Any]], columns: list[str], fmt: str) -> str:
    """Rows (values or `Stat`) as markdown, csv or json text."""
    if fmt not in FORMATS:
        raise ConfigError("--format", fmt, f"must be one of {', '.join(FORMATS)}")
    if fmt == "json":
        plain = [
            {c: (r[c].as_dict() if isinstance(r[c], Stat) else r[c]) for c in columns} for r in rows
        ]
        return json.dumps(plain, indent=2, allow_nan=True, default=str) + "\n"
    if fmt == "csv":
        header: list[str] = []
        for c in columns:
            stats = [r[c] for r in rows if isinstance(r[c], Stat)]
            if stats and any(s.counts is not None for s in stats):
                header.append(c)
            elif stats:
                header.extend([f"{c}_mean", f"{c}_std", f"{c}_n"])
            else:
                header.append(c)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            line: list[Any] = []
            for c in columns:
                v = r[c]
                if isinstance(v, Stat) and (v.counts is not None or f"{c}_mean" not in header):
                    line.append(v.text())
                elif isinstance(v, Stat):
                    line.extend([_raw(v.mean), _raw(v.std), v.n])
                elif f"{c}_mean" in header:
                    line.extend([v, "", ""])
                else:
                    line.append(_cell(v))
            w.writerow(line)
        return buf.getvalue()
    cells = [
        [r[c].text() if isinstance(r[c], Stat) else _cell(r[c]) for c in columns] for r in rows
    ]
    widths = [
        max(len(c), *(len(row[i]) for row in cells)) if cells else len(c)
        for i, c in enumerate(columns)
    ]
    lines = [
        "| " + " | ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True)) + " |",
        "|" + "|".join("-" * (w + 2) for w in widths) + "|",
    ]
    lines += [
        "| " + " | ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)) + " |"
        for row in cells
    ]
    return "\n".join(lines) + "\n"


def table(
    db: str | Path,
    metrics: list[str] | None = None,
    group_by: list[str] | None = None,
    fmt: str = "markdown",
) -> str:
    """The grouped table of a results database as text (``metrics == ["table4"]``: Table 4)."""
    meta, records = load(db)
    if metrics == [TABLE4]:
        return render(*table4_rows(records), fmt)
    group_by = default_group_by(meta, records) if group_by is None else group_by
    metrics = check_metrics(metrics or default_metrics(meta, records), records)
    rows = group_rows(records, group_by, metrics)
    return render(rows, [*group_by, "n_ok", "n_failed", *metrics], fmt)


def table4_rows(records: list[RunRecord]) -> tuple[list[dict[str, Any]], list[str]]:
    """The paper's Table 4 layout: a row per resolution, per length the simulated map time in
    minutes (mean ± spread over seeds) beside the paper's, and a first row of robots."""
    from caveswarm.mapping.feasibility import (
        PAPER_LENGTHS_M,
        PAPER_MAP_TIME_MIN,
        PAPER_RES_MM2_PER_PX,
        PAPER_ROBOTS,
    )

    if not records:
        raise ConfigError("--table", TABLE4, "the database holds no runs")
    try:
        lengths = sorted({float(lookup(r, LENGTH)) for r in records})
        resolutions = sorted({float(lookup(r, RESOLUTION)) for r in records})
    except KeyError as exc:
        raise ConfigError("--table", TABLE4, f"runs have no {exc.args[0]}") from None

    def paper(axis: Any, value: float) -> int | None:
        hits = [i for i, a in enumerate(axis) if math.isclose(a, value)]
        return hits[0] if hits else None

    def cell(length: float, res: float | None, metric: str, scale: float) -> Stat:
        vals = [
            r.metrics[metric] / scale
            for r in records
            if r.status == "ok"
            and metric in r.metrics
            and math.isclose(float(lookup(r, LENGTH)), length)
            and (res is None or math.isclose(float(lookup(r, RESOLUTION)), res))
        ]
        return stat(vals)

    # The mapping's end (map_time_s) where the runs recorded it, else the mission's end.
    time_key = "map_time_s" if any("map_time_s" in r.metrics for r in records) else "time_s"
    columns = ["resolution (mm^2/px)"]
    for d in lengths:
        columns += [f"{d:g} m sim (min)", f"{d:g} m paper"]
    robots_row: dict[str, Any] = {"resolution (mm^2/px)": "robots"}
    for d in lengths:
        li = paper(PAPER_LENGTHS_M, d)
        robots_row[f"{d:g} m sim (min)"] = cell(d, None, "robots", 1.0)
        robots_row[f"{d:g} m paper"] = "" if li is None else int(PAPER_ROBOTS[li])
    rows = [robots_row]
    for res in resolutions:
        row: dict[str, Any] = {"resolution (mm^2/px)": _num(res)}
        ri = paper(PAPER_RES_MM2_PER_PX, res)
        for d in lengths:
            li = paper(PAPER_LENGTHS_M, d)
            row[f"{d:g} m sim (min)"] = cell(d, res, time_key, 60.0)
            row[f"{d:g} m paper"] = (
                "" if li is None or ri is None else int(PAPER_MAP_TIME_MIN[ri, li])
            )
        rows.append(row)
    return rows, columns


def _num(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v == 0 or 1e-3 <= abs(v) < 1e6:
            return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
        return f"{v:.3e}"
    return str(v)


def _cell(v: Any) -> str:
    if isinstance(v, list | dict):
        return json.dumps(v, separators=(",", ":"))
    return _num(v)


def _raw(v: float | None) -> str | float:
    return "" if v is None else v
