"""The standard figures of a sweep, drawn from its results database (matplotlib, Agg).

Each figure is drawn when the sweep holds what it needs:

- ``map_time``: map time versus resolution, a line per cave length, with the paper's Table 4;
- ``coverage``: coverage versus time, from a recorded curve (a metric named ``coverage_*`` whose
  value is a list of [t_s, fraction] pairs);
- ``robots_vs_range``: robots used versus radio range, a line per link model;
- ``failures``: mission time and coverage versus the number of robots lost;
- ``overview``: otherwise, the sweep's first metric versus its first parameter.

Replicates are drawn as mean with a bar of one standard deviation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from caveswarm.atomic import atomic_write
from caveswarm.errors import ConfigError
from caveswarm.sweep.report import LENGTH, RESOLUTION, load, lookup, stat
from caveswarm.sweep.store import RunRecord

Panel = Callable[[Any, list[RunRecord]], None]


def standard_figures(db: str | Path, path: str | Path) -> list[str]:
    """Draw every standard figure that applies into one file; the names of those drawn."""
    meta, records = load(db)
    ok = [r for r in records if r.status == "ok"]
    if not ok:
        raise ConfigError("--plot", str(path), "the database holds no finished run to plot")
    panels = [(name, draw) for name, applies, draw in _FIGURES if applies(ok)]
    if not panels:
        listed = (meta.get("sweep") or {}).get("metrics") or []
        panels = [("overview", lambda ax, rs: _overview(ax, rs, listed))]

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(2, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 4.6 * rows), squeeze=False)
    for ax, (_, draw) in zip(axes.flat, panels, strict=False):
        draw(ax, ok)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    fig.tight_layout()
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120), field="--plot")
    finally:
        plt.close(fig)
    return [name for name, _ in panels]


# --- helpers -----------------------------------------------------------------------------------
def _value(r: RunRecord, dotted: str) -> Any:
    try:
        return lookup(r, dotted)
    except KeyError:
        return None


def _distinct(records: list[RunRecord], key: Callable[[RunRecord], Any]) -> list[Any]:
    seen: list[Any] = []
    for r in records:
        v = key(r)
        if v is not None and v not in seen:
            seen.append(v)
    return seen


def _has(records: list[RunRecord], metric: str) -> bool:
    return any(isinstance(r.metrics.get(metric), int | float) for r in records)


def _series(
    ax: Any,
    records: list[RunRecord],
    x: Callable[[RunRecord], Any],
    y: Callable[[RunRecord], float | None],
    label: str | None,
    **style: Any,
) -> Any:
    """Mean and standard deviation of y at each x (sorted), as an errorbar line."""
    xs = sorted(_distinct(records, x))
    means, stds, kept = [], [], []
    for xv in xs:
        s = stat([v for r in records if x(r) == xv and (v := y(r)) is not None])
        if s.mean is not None:
            kept.append(xv)
            means.append(s.mean)
            stds.append(s.std or 0.0)
    return ax.errorbar(kept, means, yerr=stds, marker="o", capsize=3, label=label, **style)


def _time_min(r: RunRecord) -> float | None:
    v = r.metrics.get("time_s")
    return v / 60.0 if isinstance(v, int | float) else None


def _metric(name: str) -> Callable[[RunRecord], float | None]:
    def get(r: RunRecord) -> float | None:
        v = r.metrics.get(name)
        return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None

    return get


def _losses(r: RunRecord) -> int:
    return len((r.scenario.get("faults") or {}).get("losses") or [])


# --- figures -----------------------------------------------------------------------------------
def _map_time_applies(records: list[RunRecord]) -> bool:
    return _has(records, "time_s") and len(_distinct(records, lambda r: _value(r, RESOLUTION))) > 1


def _map_time(ax: Any, records: list[RunRecord]) -> None:
    from caveswarm.mapping.feasibility import (
        PAPER_LENGTHS_M,
        PAPER_MAP_TIME_MIN,
        PAPER_RES_MM2_PER_PX,
    )

    res = lambda r: float(_value(r, RESOLUTION))  # noqa: E731
    for length in sorted(_distinct(records, lambda r: float(_value(r, LENGTH)))):
        runs = [r for r in records if float(_value(r, LENGTH)) == length]
        line = _series(ax, runs, res, _time_min, f"{length:g} m simulated")
        hits = [i for i, d in enumerate(PAPER_LENGTHS_M) if math.isclose(d, length)]
        if hits:
            ax.plot(
                PAPER_RES_MM2_PER_PX,
                PAPER_MAP_TIME_MIN[:, hits[0]],
                linestyle="none",
                marker="x",
                markersize=8,
                color=line[0].get_color(),
                label=f"{length:g} m paper (Table 4)",
            )
    ax.set_xlabel("resolution (mm$^2$ per pixel)")
    ax.set_ylabel("map time (min)")
    ax.set_title("Map time versus resolution")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _curve_metric(records: list[RunRecord]) -> str | None:
    for r in records:
        for k, v in r.metrics.items():
            if (
                k.startswith("coverage")
                and isinstance(v, list)
                and v
                and all(isinstance(p, list) and len(p) == 2 for p in v)
            ):
                return k
    return None


def _coverage(ax: Any, records: list[RunRecord]) -> None:
    name = _curve_metric(records)
    for r in records:
        curve = r.metrics.get(name)
        if isinstance(curve, list) and curve:
            t, f = zip(*curve, strict=True)
            label = ", ".join(f"{k}={v}" for k, v in r.params.items()) or None
            ax.plot([ti / 60.0 for ti in t], f, alpha=0.7, label=label if r.seed == 0 else None)
    ax.set_xlabel("mission time (min)")
    ax.set_ylabel("wall fraction mapped at base")
    ax.set_title("Coverage versus time")
    ax.grid(alpha=0.3)
    if len(records) <= 12:
        ax.legend(fontsize=7)


def _robots_applies(records: list[RunRecord]) -> bool:
    return (
        _has(records, "robots")
        and len(_distinct(records, lambda r: _value(r, "radio.range_m"))) > 1
    )


def _robots(ax: Any, records: list[RunRecord]) -> None:
    for model in _distinct(records, lambda r: _value(r, "radio.model")):
        runs = [r for r in records if _value(r, "radio.model") == model]
        _series(ax, runs, lambda r: float(_value(r, "radio.range_m")), _metric("robots"), model)
    ax.set_xlabel("radio range (m)")
    ax.set_ylabel("robots")
    ax.set_title("Robots needed versus radio range")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _failures_applies(records: list[RunRecord]) -> bool:
    return _has(records, "time_s") and len(_distinct(records, _losses)) > 1


def _failures(ax: Any, records: list[RunRecord]) -> None:
    line = _series(ax, records, _losses, _time_min, "mission time")
    ax.set_xlabel("robots lost")
    ax.set_ylabel("mission time (min)", color=line[0].get_color())
    ax.set_title("Mission time and coverage versus robots lost")
    ax.grid(alpha=0.3)
    if _has(records, "delivered_fraction"):
        twin = ax.twinx()
        _series(twin, records, _losses, _metric("delivered_fraction"), "coverage", color="tab:red")
        twin.set_ylabel("wall fraction mapped", color="tab:red")
        twin.set_ylim(0.0, 1.05)


def _overview(ax: Any, records: list[RunRecord], listed: list[str]) -> None:
    """The sweep's first numeric metric (or time, or coverage) versus its first parameter."""
    params = list(records[0].params)
    preferred = [*listed, "time_s", "delivered_fraction"]
    metric = next((m for m in preferred if _has(records, m)), None)
    if metric is None:
        metric = next(
            (
                k
                for k, v in records[0].metrics.items()
                if isinstance(v, int | float) and not isinstance(v, bool)
            ),
            None,
        )
    if metric is None:
        raise ConfigError("--plot", "overview", "the runs recorded no numeric metric")
    y = _time_min if metric == "time_s" else _metric(metric)
    ylabel = "time (min)" if metric == "time_s" else metric
    if not params:
        ax.bar(["all runs"], [stat([v for r in records if (v := y(r)) is not None]).mean])
    else:
        p = params[0]
        xs = _distinct(records, lambda r: _value(r, p))
        if all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs):
            _series(ax, records, lambda r: _value(r, p), y, None)
        else:
            labels = [str(x) for x in xs]
            stats = [
                stat([v for r in records if _value(r, p) == x and (v := y(r)) is not None])
                for x in xs
            ]
            ax.bar(
                labels,
                [s.mean or 0.0 for s in stats],
                yerr=[s.std or 0.0 for s in stats],
                capsize=3,
            )
            ax.tick_params(axis="x", labelrotation=30)
        ax.set_xlabel(p)
    ax.set_ylabel(ylabel)
    ax.set_title(f"{ylabel} by {params[0] if params else 'run'}")
    ax.grid(alpha=0.3)


_FIGURES: list[tuple[str, Callable[[list[RunRecord]], bool], Panel]] = [
    ("map_time", _map_time_applies, _map_time),
    ("coverage", lambda rs: _curve_metric(rs) is not None, _coverage),
    ("robots_vs_range", _robots_applies, _robots),
    ("failures", _failures_applies, _failures),
]
