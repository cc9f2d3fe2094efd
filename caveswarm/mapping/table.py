"""Table 4 in the paper's layout (rows: resolutions; columns: cave lengths), as text.

Three renderings of a `feasibility.Table4`: markdown (aligned, for the terminal and docs), csv
(one tidy row per cell and model, for spreadsheets) and json (everything, with the models'
assumptions). Each map-time cell shows the paper's value beside each model's value and the
difference model - paper.
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any

import numpy as np

from caveswarm.mapping.feasibility import (
    PAPER_FIT_TOLERANCE_MIN,
    PAPER_LENGTHS_M,
    PAPER_RES_MM2_PER_PX,
    Table4,
    hop_flight_time_s,
    table4,
)

FORMATS = ("markdown", "csv", "json")


def _num(x: float, digits: int = 1) -> str:
    return "" if not math.isfinite(x) else f"{x:.{digits}f}"


def _signed(x: float, digits: int = 1) -> str:
    if not math.isfinite(x):
        return ""
    # "+0.0" reads better than "-0.0" for a difference that rounds to nothing.
    return f"{x:+.{digits}f}" if round(x, digits) != 0 else f"{0:+.{digits}f}"


def _length_label(d_m: float) -> str:
    return f"{d_m / 1000:g} km" if d_m >= 100 else f"{d_m:g} m"


def paper_fit_check() -> tuple[bool, float, tuple[float, float]]:
    """(within 1.2 min of all 24 cells?, max |diff| min, (res, length_m) of the worst cell)."""
    full = table4(PAPER_LENGTHS_M, PAPER_RES_MM2_PER_PX, models=("paper_fit",))
    diff = np.abs(full.diff_min("paper_fit"))
    i, j = np.unravel_index(int(np.nanargmax(diff)), diff.shape)
    worst = (float(full.res_mm2_per_px[i]), float(full.lengths_m[j]))
    return full.fit_within_tolerance("paper_fit"), float(diff[i, j]), worst


def _pad_table(headers: list[str], rows: list[list[str]], right: list[bool]) -> str:
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(headers)]

    def line(cells: list[str]) -> str:
        out = [
            c.rjust(w) if rj else c.ljust(w) for c, w, rj in zip(cells, widths, right, strict=True)
        ]
        return "| " + " | ".join(out) + " |"

    rule = (
        "|"
        + "|".join(
            ("-" * (w + 1) + ":") if rj else ("-" * (w + 2))
            for w, rj in zip(widths, right, strict=True)
        )
        + "|"
    )
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def summary_lines(tab: Table4) -> list[str]:
    """Plain sentences under the table: robots, ranges, and each model against the paper."""
    lines = []
    has_paper = np.isfinite(tab.paper_robots)
    if has_paper.any():
        same = int((tab.paper_robots[has_paper] == tab.robots[has_paper]).sum())
        lines.append(
            f"robots: eq. 7 rounded up, N = ceil(d/{tab.setup.link_range_m:g}) + 2: equals the "
            f"paper in {same} of {int(has_paper.sum())} columns."
        )
    has_r = np.isfinite(tab.paper_range_m)
    if has_r.any():
        dr = np.max(np.abs(tab.range_m[has_r] - tab.paper_range_m[has_r]))
        lines.append(
            f"camera range: eq. 6 inverse, D = sqrt(r N_H N_V f^2 / (l_H l_V)); the paper prints "
            f"2 decimals (largest difference {dr:.3f} m)."
        )
    ok, worst, (wr, wd) = paper_fit_check()
    verdict = "WITHIN" if ok else "NOT within"
    lines.append(
        f"paper_fit (a FIT of this table, not a derivation): {verdict} "
        f"{PAPER_FIT_TOLERANCE_MIN:g} min of all 24 paper cells "
        f"(largest |diff| {worst:.2f} min, at {wr:g} mm^2/px, {_length_label(wd)})."
    )
    for m in tab.models:
        if m.name == "paper_fit":
            continue
        if not m.available:
            lines.append(f"{m.name}: not available yet ({m.assumptions[0]}).")
            continue
        n = tab.n_paper_cells
        if n:
            ratio = tab.map_time_min[m.name] / tab.paper_map_time_min
            lines.append(
                f"{m.name}: largest |diff| {tab.max_abs_diff_min(m.name):.1f} min over {n} paper "
                f"cells; {np.nanmin(ratio):.2f} to {np.nanmax(ratio):.2f} times the paper."
            )
        if m.name == "eq9_literal":
            t1 = float(hop_flight_time_s(np.asarray(tab.setup.link_range_m), tab.setup))
            t2 = hop_flight_time_s(2.0 * tab.range_m, tab.setup)
            lines.append(
                f"  hop physics (Mars, apex <= {tab.setup.max_apex_m:.2f} m): 30 m hop "
                f"{t1:.2f} s; 2R hops {t2.min():.2f} to {t2.max():.2f} s. "
                "Eq. 9 adds the hop count T_h as minutes, as printed."
            )
    lines.append("models and their assumptions: docs/paper.md (or --format json).")
    return lines


def render_markdown(tab: Table4) -> str:
    """Table 4 in the paper's layout: per length the paper's value, then each model's value and
    its difference from the paper (model - paper, minutes)."""
    headers = ["res mm^2/px", "range m (paper)"]
    for d in tab.lengths_m:
        headers += [_length_label(d), *(m.label for m in tab.models)]
    right = [True] * len(headers)
    robots_row = ["robots", "paper / eq.7"]
    for j in range(tab.lengths_m.size):
        pr = tab.paper_robots[j]
        paper = f"{pr:.0f} / " if math.isfinite(pr) else "- / "
        robots_row += [f"{paper}{tab.robots[j]}", *("" for _ in tab.models)]
    rows = [robots_row]
    for i, r in enumerate(tab.res_mm2_per_px):
        pr = tab.paper_range_m[i]
        rng = f"{tab.range_m[i]:.3f}" + (f" ({pr:.2f})" if math.isfinite(pr) else "")
        row = [f"{r:g}", rng]
        for j in range(tab.lengths_m.size):
            paper = tab.paper_map_time_min[i, j]
            row.append(_num(paper, 0) or "-")
            for m in tab.models:
                v = tab.map_time_min[m.name][i, j]
                if not math.isfinite(v):
                    row.append("n/a")
                    continue
                diff = f" {_signed(v - paper)}" if math.isfinite(paper) else ""
                row.append(f"{v:.1f}{diff}")
        rows.append(row)
    legend = [f"  {m.label}: {m.name}, {m.description}" for m in tab.models]
    title = [
        "Table 4: robots and map time (min) to map a cave "
        f"{tab.setup.tube_height_m:g} m high, {tab.setup.tube_width_m:g} m wide (Mars)",
        "each length: the paper's map time, then each model's map time and (model - paper):",
        *legend,
        "",
    ]
    return "\n".join([*title, _pad_table(headers, rows, right), "", *summary_lines(tab)]) + "\n"


def _cell_records(tab: Table4) -> list[dict[str, Any]]:
    recs = []
    for i, r in enumerate(tab.res_mm2_per_px):
        for j, d in enumerate(tab.lengths_m):
            for m in tab.models:
                v = tab.map_time_min[m.name][i, j]
                p = tab.paper_map_time_min[i, j]
                recs.append(
                    {
                        "length_m": float(d),
                        "res_mm2_per_px": float(r),
                        "range_m": float(tab.range_m[i]),
                        "paper_range_m": _none(tab.paper_range_m[i]),
                        "robots": int(tab.robots[j]),
                        "paper_robots": _none(tab.paper_robots[j]),
                        "model": m.name,
                        "map_time_min": _none(v),
                        "paper_map_time_min": _none(p),
                        "diff_min": _none(v - p),
                    }
                )
    return recs


def _none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def render_csv(tab: Table4) -> str:
    """One row per (resolution, length, model); blank where the paper has no value."""
    recs = _cell_records(tab)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(recs[0]), lineterminator="\n")
    writer.writeheader()
    for rec in recs:
        writer.writerow({k: "" if v is None else v for k, v in rec.items()})
    return buf.getvalue()


def render_json(tab: Table4) -> str:
    """Everything: axes, paper values (null outside its cells), each model with assumptions."""
    ok, worst, (wr, wd) = paper_fit_check()

    def grid(a: np.ndarray) -> list[list[float | None]]:
        return [[_none(x) for x in row] for row in a]

    doc = {
        "title": "Table 4: robots and map time to map a cave",
        "setup": {
            "tube_height_m": tab.setup.tube_height_m,
            "tube_width_m": tab.setup.tube_width_m,
            "link_range_m": tab.setup.link_range_m,
            "g_m_s2": tab.setup.g_m_s2,
            "max_apex_m": tab.setup.max_apex_m,
            "turret_turn_min": tab.setup.turret_turn_min,
        },
        "lengths_m": tab.lengths_m.tolist(),
        "res_mm2_per_px": tab.res_mm2_per_px.tolist(),
        "range_m": tab.range_m.tolist(),
        "paper_range_m": [_none(x) for x in tab.paper_range_m],
        "robots": tab.robots.tolist(),
        "paper_robots": [_none(x) for x in tab.paper_robots],
        "paper_map_time_min": grid(tab.paper_map_time_min),
        "models": [
            {
                "name": m.name,
                "description": m.description,
                "assumptions": list(m.assumptions),
                "is_fit": m.is_fit,
                "available": m.available,
                "map_time_min": grid(tab.map_time_min[m.name]),
                "diff_min": grid(tab.diff_min(m.name)),
                "max_abs_diff_min": _none(tab.max_abs_diff_min(m.name)),
            }
            for m in tab.models
        ],
        "paper_fit_check": {
            "within_tolerance": ok,
            "tolerance_min": PAPER_FIT_TOLERANCE_MIN,
            "cells": 24,
            "max_abs_diff_min": worst,
            "worst_cell": {"res_mm2_per_px": wr, "length_m": wd},
        },
        "cells": _cell_records(tab),
    }
    return json.dumps(doc, indent=2) + "\n"


def render(tab: Table4, fmt: str) -> str:
    """Render in one of FORMATS."""
    return {"markdown": render_markdown, "csv": render_csv, "json": render_json}[fmt](tab)
