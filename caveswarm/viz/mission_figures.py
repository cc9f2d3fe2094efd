"""Figures of one mission: plan view, long section with hop arcs, timeline, and coverage versus
time, from a finished `World` (`mission_figures` writes them all, with the animation of
`viz.mission_animation`).

What moved and when comes from the event log, replayed by `caveswarm.sim.replay.MissionReplay`;
when each face was imaged and delivered comes from the World's own stamps
(`sim.replay.FaceTimes`). This module only draws. Every figure is written atomically
(`save_figure`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from caveswarm.physics.body import gravity_mps2  # noqa: E402
from caveswarm.sim.replay import FaceTimes, MissionReplay, coverage_curve, panorama_stops  # noqa: E402
from caveswarm.viz.cave_figures import save_figure  # noqa: E402
from caveswarm.viz.mission_draw import (  # noqa: E402
    ACTIVITY_COLOURS,
    COVER_COLOURS,
    STATUS_STYLE,
    WallBands,
    draw_links,
    draw_robots,
    fmt_time,
    plan_bounds,
    plan_exaggeration,
    robot_colours,
    route_tree,
    section_xy,
    setup_plan_axes,
    setup_section_axes,
    time_unit,
)

if TYPE_CHECKING:
    from caveswarm.sim.world import World

_LABEL = {"idle": "idle / relaying in place", "waiting": "waiting on the surface"}


def plan_view(world: World, path: str | os.PathLike) -> Path:
    """Plan view at the end of the mission: the cave, robots by status, radio links (routes to
    Base 0 bold), and the target walls' coverage in bands along each side of the passages
    (delivered to Base 0, imaged only, not imaged); below, coverage along the main passage."""
    from caveswarm.sim.world import STATUS_NAMES

    cave = world.cave
    exag = plan_exaggeration(cave)
    lo, hi = plan_bounds(cave)
    span = hi - lo
    width_in = 14.0
    plan_h = float(np.clip(width_in * span[1] * exag / max(span[0], 1e-6), 2.0, 9.0))
    fig = plt.figure(figsize=(width_in, plan_h + 3.4))
    gs = fig.add_gridspec(2, 1, height_ratios=[plan_h + 0.6, 2.4], hspace=0.35)
    ax = fig.add_subplot(gs[0])
    exag = setup_plan_axes(ax, cave)
    bands = WallBands(world)
    imaged = world.coverage.best_res_mm2_per_px <= world.res_target
    delivered = world.delivered_res <= world.res_target
    states = bands.states(imaged, delivered)
    ax.add_collection(
        LineCollection(
            bands.segments, colors=bands.colours(states), linewidths=3.5, capstyle="butt", zorder=2
        )
    )
    links, routes = world.links()
    pos = world.node_positions
    draw_links(ax, pos[:, :2], links.pairs, route_tree(routes))
    status = np.array([STATUS_NAMES[s] for s in world.status], dtype=object)
    draw_robots(ax, world.pos[:, :2], status)
    summ = world.summary()
    ax.set_title(
        f"{world.scenario.name}: plan at t = {fmt_time(world.t)} ({summ['outcome']}); "
        f"delivered {summ['delivered_fraction']:.0%} of the target walls at "
        f"<= {world.res_target:g} mm$^2$/px",
        fontsize=11,
    )
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="#0072b2", lw=1.8, label="radio link on a route to Base 0"),
        Line2D([], [], color="#8fb8d8", lw=0.8, label="other radio link"),
    ] + [Patch(color=c, label=f"wall {k}") for k, c in COVER_COLOURS.items()]
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False
    )

    ax2 = fig.add_subplot(gs[1])
    _coverage_profile(ax2, world, imaged, delivered)
    return save_figure(fig, path)


def _coverage_profile(ax, world: World, imaged: np.ndarray, delivered: np.ndarray) -> None:
    cov = world.coverage
    station, _, pid, _ = cov._wall_geometry()
    p = world.cave.passages[0]
    bin_m = float(np.clip(p.length_m / 250.0, 0.5, 10.0))
    sel = world.target_mask & (pid == 0)
    edges = np.arange(p.station_m[0], p.station_m[-1] + bin_m, bin_m)
    idx = np.clip(((station[sel] - edges[0]) // bin_m).astype(int), 0, edges.size - 1)
    a = cov.area_m2[sel]
    tot = np.bincount(idx, a, minlength=edges.size)
    fd = np.bincount(idx, a * delivered[sel], minlength=edges.size)
    fi = np.bincount(idx, a * imaged[sel], minlength=edges.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        fd, fi = np.where(tot > 0, fd / tot, np.nan), np.where(tot > 0, fi / tot, np.nan)
    x = np.append(edges, edges[-1] + bin_m)
    ax.stairs(fi, x, fill=True, color=COVER_COLOURS["imaged"], label="imaged, not yet delivered")
    ax.stairs(fd, x, fill=True, color=COVER_COLOURS["delivered"], label="delivered to Base 0")
    goal = world.scenario.mission.coverage_fraction
    ax.axhline(goal, color="k", ls="--", lw=0.8, label=f"mission goal ({goal:.0%} overall)")
    ax.set_xlim(edges[0], edges[-1] + bin_m)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("target wall fraction")
    ax.set_xlabel("station along the main passage (m)")
    ax.set_title(f"coverage of the main passage's target walls, per {bin_m:.2g} m", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncol=3)


def long_section_arcs(
    replay: MissionReplay,
    path: str | os.PathLike,
    stops: list[tuple[np.ndarray, int]] | None = None,
) -> Path:
    """Long section of the main passage (floor and ceiling) with every hop arc flown in it,
    one colour per robot, and the panorama stops; the lower panel zooms on the first stretch,
    where the arcs of a long cave can be told apart."""
    cave = replay.cave
    p0 = cave.passages[0]
    length = float(p0.station_m[-1])
    zoom_m = min(length, max(40.0, min(length / 2.0, 80.0)))
    fig, axes = plt.subplots(
        2, 1, figsize=(14, 7.0), gridspec_kw={"height_ratios": [1.0, 1.3], "hspace": 0.42}
    )
    colours = robot_colours(replay.n_robots)
    hops = [m for m in replay.moves if m.action in ("hop", "travel")]
    arcs = [section_xy(cave, m.path) for m in hops]
    sec = None
    for ax, xmax in ((axes[0], length), (axes[1], zoom_m)):
        sec = setup_section_axes(ax, cave, xmax, sec)
        for xy, m in zip(arcs, hops, strict=True):
            ax.plot(xy[:, 0], xy[:, 1], color=colours[m.robot], lw=0.9, alpha=0.85, zorder=3)
        if stops:
            sxy = section_xy(cave, np.array([q for q, _ in stops]))
            ax.scatter(
                sxy[:, 0],
                sxy[:, 1],
                marker="o",
                s=16,
                color="#009e73",
                ec="k",
                lw=0.3,
                zorder=4,
                label=f"panorama ({len(stops)})",
            )
    axes[0].set_xlabel("")
    depth = cave.base0[2] - cave.base1[2]
    axes[0].set_title(
        f"long section of the main passage: {len(hops)} hops and travels "
        f"(colour: robot); Base 0 is {depth:.0f} m above Base 1, up the shaft",
        fontsize=11,
    )
    axes[1].set_title(
        f"first {zoom_m:.0f} m; arcs are parabolas through the logged take-off "
        f"and landing points in the logged flight time, "
        f"g = {gravity_mps2(cave.spec.body):.2f} m/s$^2$",
        fontsize=10,
    )
    handles, _ = axes[0].get_legend_handles_labels()
    flew = sorted({m.robot for m in hops})
    if len(flew) <= 16:
        handles += [Line2D([], [], color=colours[r], label=f"robot {r}") for r in flew]
    axes[0].legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False
    )
    return save_figure(fig, path)


def timeline(replay: MissionReplay, path: str | os.PathLike, title: str = "") -> Path:
    """Per robot, what it was doing over the mission, as coloured bars."""
    n = replay.n_robots
    unit, uname = time_unit(replay.t_end_s)
    fig, ax = plt.subplots(figsize=(14, float(np.clip(1.2 + 0.32 * n, 3.0, 16.0))))
    by = {a: [[] for _ in range(n)] for a in ACTIVITY_COLOURS}
    for iv in replay.intervals:
        by[iv.activity][iv.robot].append((iv.t0_s / unit, (iv.t1_s - iv.t0_s) / unit))
    for a, colour in ACTIVITY_COLOURS.items():
        for i in range(n):
            if by[a][i]:
                ax.broken_barh(by[a][i], (i - 0.38, 0.76), facecolors=colour, edgecolor="none")
    radio = np.flatnonzero(np.isfinite(replay.radio_fail_s))
    if radio.size:
        ax.scatter(
            replay.radio_fail_s[radio] / unit,
            radio,
            marker="v",
            color="#d55e00",
            zorder=4,
            label="radio lost",
        )
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_yticks(range(n), [f"robot {i}" for i in range(n)], fontsize=8 if n <= 40 else 5)
    ax.set_xlim(0, replay.t_end_s / unit)
    ax.set_xlabel(f"mission time ({uname})")
    ax.grid(True, axis="x", alpha=0.3)
    totals = replay.time_in_s()
    team = max(replay.t_end_s * n, 1e-9)
    handles = [
        Patch(color=c, label=f"{_LABEL.get(a, a)} ({totals[a].sum() / team:.0%})")
        for a, c in ACTIVITY_COLOURS.items()
        if totals[a].sum() > 0
    ]
    if radio.size:
        handles.append(Line2D([], [], marker="v", ls="", color="#d55e00", label="radio lost"))
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.005, 1.0),
        fontsize=8,
        frameon=False,
        title="share of robot time",
        title_fontsize=8,
    )
    ax.set_title(
        title
        or f"what each robot did (mission {replay.outcome or 'log'}, {fmt_time(replay.t_end_s)})",
        fontsize=11,
    )
    return save_figure(fig, path)


def coverage_vs_time(world: World, times: FaceTimes, path: str | os.PathLike) -> Path:
    """Fraction of the target walls imaged and delivered to Base 0 over the mission, with the
    goal, and the bytes delivered (right axis)."""
    t, imaged, delivered = coverage_curve(times, world.coverage.area_m2, world.target_mask)
    t_end = max(world.t, float(t[-1]) if t.size else 0.0, 1e-9)
    unit, uname = time_unit(t_end)
    fig, ax = plt.subplots(figsize=(10, 5.2))
    x = np.append(t, t_end) / unit
    for y, kind, lw, label in (
        (imaged, "imaged", 1.6, "imaged at the target resolution"),
        (delivered, "delivered", 2.2, "delivered to Base 0 (counts as mapped)"),
    ):
        ax.step(x, np.append(y, y[-1]), where="post", color=COVER_COLOURS[kind], lw=lw, label=label)
    goal = world.scenario.mission.coverage_fraction
    ax.axhline(goal, color="k", ls="--", lw=0.8, label=f"goal {goal:.0%}")
    ax.axvline(
        world.t / unit,
        color="0.4",
        ls=":",
        lw=1.0,
        label=f"end: {world.outcome or 'running'} at {fmt_time(world.t)}",
    )
    ax.set_ylim(0, 1.02)
    ax.set_xlim(0, t_end / unit * 1.01)
    ax.set_xlabel(f"mission time ({uname})")
    ax.set_ylabel("fraction of the target walls")
    ax.grid(True, alpha=0.3)
    rows = world.transport.delivered()
    if rows["bytes"].size:
        order = np.argsort(rows["delivered_s"], kind="stable")
        ax2 = ax.twinx()
        ax2.plot(
            rows["delivered_s"][order] / unit,
            np.cumsum(rows["bytes"][order]) / 1e6,
            color="0.55",
            lw=0.9,
            label="data delivered (MB, right)",
        )
        ax2.set_ylabel("data delivered to Base 0 (MB)", color="0.4")
        ax2.set_ylim(0, None)
        h2, l2 = ax2.get_legend_handles_labels()
    else:
        h2, l2 = [], []
    h1, l1 = ax.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="lower right", fontsize=8)
    note = "" if times.exact else " (approximate times, from an older record)"
    ax.set_title(
        f"{world.scenario.name}: coverage at <= {world.res_target:g} mm$^2$/px over time{note}",
        fontsize=11,
    )
    return save_figure(fig, path)


FIGURE_NAMES = ("plan.png", "long_section.png", "timeline.png", "coverage_vs_time.png")


def mission_figures(
    world: World,
    out_dir: str | os.PathLike,
    animation: bool = True,
    max_frames: int = 120,
) -> list[Path]:
    """Write every figure of a finished World into `out_dir`; returns the paths written."""
    from caveswarm.viz.mission_animation import animate

    out = Path(out_dir)
    replay = MissionReplay.from_world(world)
    times = FaceTimes.from_world(world)
    paths = [
        plan_view(world, out / "plan.png"),
        long_section_arcs(replay, out / "long_section.png", panorama_stops(world.log, replay)),
        timeline(
            replay,
            out / "timeline.png",
            title=f"{world.scenario.name}: what each robot did (mission {world.outcome}, "
            f"{fmt_time(world.t)})",
        ),
        coverage_vs_time(world, times, out / "coverage_vs_time.png"),
    ]
    if animation:
        paths.append(animate(replay, out / "mission.gif", world, times, max_frames=max_frames))
    return paths


__all__ = [
    "ACTIVITY_COLOURS",
    "COVER_COLOURS",
    "FIGURE_NAMES",
    "STATUS_STYLE",
    "coverage_vs_time",
    "long_section_arcs",
    "mission_figures",
    "plan_view",
    "timeline",
]
