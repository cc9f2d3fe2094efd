"""Drawing pieces shared by the mission figures and the animation: the colour tables, the cave
in plan and in long section, the wall-coverage bands, robots and radio links, time units.

Everything here draws; what is drawn (positions, activities, face times) comes from
`caveswarm.sim.replay` and the World.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from caveswarm.cave import Cave  # noqa: E402
from caveswarm.viz.cave_figures import long_section  # noqa: E402

if TYPE_CHECKING:
    from caveswarm.sim.world import World

# Timeline activities, in drawing order, with their colours (colour-blind-safe Okabe-Ito).
ACTIVITY_COLOURS = {
    "waiting": "#d9d9d9",  # stowed at Base 0 on the rim
    "idle": "#ece6d6",  # in the cave, no action: standing by (a relay in place relays)
    "descending": "#56b4e9",
    "ascending": "#0072b2",
    "hopping": "#e69f00",
    "imaging": "#009e73",
    "holding": "#cc79a7",  # an explicit hold: waiting in place, relaying
    "failed": "#3a3a3a",
}
STATUS_STYLE = {  # marker, colour, label
    "stowed": ("s", "#999999", "stowed (on the surface)"),
    "active": ("o", "#0072b2", "active"),
    "failed": ("X", "#d55e00", "failed"),
}
COVER_COLOURS = {
    "delivered": "#009e73",
    "imaged": "#e69f00",
    "not imaged": "#d0d0d0",
}
ROCK, ROCK_EDGE = "#e8dcc8", "#8c7355"


def time_unit(t_end_s: float) -> tuple[float, str]:
    if t_end_s > 3 * 3600:
        return 3600.0, "h"
    if t_end_s > 180:
        return 60.0, "min"
    return 1.0, "s"


def plan_exaggeration(cave: Cave) -> float:
    """Vertical (y) exaggeration that keeps a long straight tube readable in plan: a 120 m by
    4 m tube drawn to scale is a line."""
    lo, hi = plan_bounds(cave)
    span = hi - lo
    return float(np.clip(span[0] / max(span[1], 1e-6) / 6.0, 1.0, 25.0))


def plan_bounds(cave: Cave) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = cave.footprint.bounds
    return np.array([x0, y0]), np.array([x1, y1])


def draw_footprint(ax, cave: Cave) -> None:
    fp = cave.footprint
    polys = getattr(fp, "geoms", [fp])
    for poly in polys:
        ax.fill(*poly.exterior.xy, color=ROCK, ec=ROCK_EDGE, lw=0.6, zorder=0)
        for ring in poly.interiors:
            ax.fill(*ring.xy, color="white", zorder=0)
    for p in cave.passages:
        ax.plot(p.floor[:, 0], p.floor[:, 1], lw=0.5, ls=":", color=ROCK_EDGE, zorder=1)
    if len(cave.boulders):
        ax.scatter(
            cave.boulders[:, 0],
            cave.boulders[:, 1],
            s=np.clip(cave.boulders[:, 3] * 20, 2, 40),
            color="#8c8c8c",
            zorder=1,
        )


def draw_bases(ax, cave: Cave, section: bool = False) -> None:
    if section:
        ax.scatter([0.0], [cave.base1[2]], marker="^", s=70, color="#d55e00", zorder=6)
        ax.annotate(
            "Base 1",
            (0.0, cave.base1[2]),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            color="#d55e00",
        )
        return
    depth = cave.base0[2] - cave.base1[2]
    for xy, marker, size, colour, label in (
        (cave.base1[:2], "^", 90, "#d55e00", "Base 1 (foot of the skylight)"),
        (cave.base0[:2], "D", 50, "#f0e442", f"Base 0 (on the rim, {depth:.0f} m up)"),
    ):
        ax.scatter(*xy, marker=marker, s=size, color=colour, ec="k", lw=0.5, zorder=6, label=label)


class WallBands:
    """Coverage of the target walls in bins along each passage and side (left, right), drawn as
    bands just outside the passage in plan."""

    def __init__(self, world: World, bin_m: float | None = None) -> None:
        cave = world.cave
        cov = world.coverage
        station, angle, passage, _ = cov._wall_geometry()
        mask = world.target_mask
        total = sum(p.length_m for p in cave.passages)
        self.bin_m = bin_m or float(np.clip(total / 500.0, 0.5, 10.0))
        segs = []
        first = {}  # (passage, side) -> index of its first band; bands run along the station
        n_bins = {}
        for k, p in enumerate(cave.passages):
            edges = np.arange(p.station_m[0], p.station_m[-1] + self.bin_m, self.bin_m)
            n_bins[k] = edges.size - 1
            for side, sign in ((0, 1.0), (1, -1.0)):  # normal points left (angle 90)
                off = sign * (
                    0.5 * np.interp(edges, p.station_m, p.width_m)
                    + 0.12 * max(float(np.median(p.width_m)), 1.0)
                )
                xy = np.stack(
                    [
                        np.interp(edges, p.station_m, p.floor[:, j])
                        + off * np.interp(edges, p.station_m, p.normal[:, j])
                        for j in (0, 1)
                    ],
                    axis=1,
                )
                first[k, side] = len(segs)
                segs.extend(np.stack([xy[:-1], xy[1:]], axis=1))
        self.segments = segs
        # Each target face's band: passage, side (left 0..180 deg, right 180..360), bin.
        faces = np.flatnonzero(mask)
        q = passage[faces]
        side = (angle[faces] >= 180.0).astype(int)
        s0 = np.array([p.station_m[0] for p in cave.passages])[q]
        nb = np.array([n_bins[k] for k in range(len(cave.passages))])[q]
        b = np.floor((station[faces] - s0) / self.bin_m).astype(int)
        start = np.array([[first[k, 0], first[k, 1]] for k in range(len(cave.passages))])
        band = np.where((b >= 0) & (b < nb), start[q, side] + b, -1)
        keep = band >= 0
        self.faces, self.band = faces[keep], band[keep]
        self.area = cov.area_m2[self.faces]
        self.band_area = np.bincount(self.band, self.area, minlength=len(segs))

    def states(self, imaged: np.ndarray, delivered: np.ndarray) -> np.ndarray:
        """Per band: 2 delivered, 1 imaged only, 0 not imaged (by half its target area), -1 no
        target wall. `imaged` and `delivered` are boolean over all faces."""
        n = len(self.segments)
        fi = np.bincount(self.band, self.area * imaged[self.faces], minlength=n)
        fd = np.bincount(self.band, self.area * delivered[self.faces], minlength=n)
        half = 0.5 * self.band_area
        out = np.where(fd >= half, 2, np.where(fi >= half, 1, 0))
        out[self.band_area <= 0] = -1
        return out

    def colours(self, states: np.ndarray) -> list:
        table = {
            2: COVER_COLOURS["delivered"],
            1: COVER_COLOURS["imaged"],
            0: COVER_COLOURS["not imaged"],
            -1: (0, 0, 0, 0),
        }
        return [table[int(s)] for s in states]


def draw_links(
    ax, pos_xy: np.ndarray, pairs: np.ndarray, tree: set | None = None, lw: float = 1.0
) -> LineCollection | None:
    if len(pairs) == 0:
        return None
    segs = pos_xy[pairs]
    on_tree = np.array([tuple(sorted(p)) in tree for p in pairs.tolist()]) if tree else None
    colours = [
        "#0072b2" if (on_tree is not None and on_tree[j]) else "#8fb8d8" for j in range(len(pairs))
    ]
    widths = [
        1.8 * lw if (on_tree is not None and on_tree[j]) else 0.7 * lw for j in range(len(pairs))
    ]
    lc = LineCollection(segs, colors=colours, linewidths=widths, zorder=3, alpha=0.9)
    ax.add_collection(lc)
    return lc


def route_tree(routes) -> set:
    nh = routes.next_hop
    return {tuple(sorted((int(a), int(b)))) for a, b in enumerate(nh) if b >= 0}


def draw_robots(
    ax, xy: np.ndarray, status: np.ndarray, legend: bool = True, s: float = 38.0
) -> None:
    for name, (marker, colour, label) in STATUS_STYLE.items():
        sel = status == name
        if sel.any() or (legend and name != "stowed"):
            ax.scatter(
                xy[sel, 0],
                xy[sel, 1],
                marker=marker,
                s=s,
                color=colour,
                ec="k",
                lw=0.5,
                zorder=5,
                label=f"robots: {label} ({int(sel.sum())})" if legend else None,
            )


def section_xy(cave: Cave, pts: np.ndarray) -> np.ndarray:
    """(station on the main passage, z) of points (K, 3); NaN where not on the main passage."""
    pts = np.asarray(pts, float).reshape(-1, 3)
    station, _, passage = cave.locate(pts)
    out = np.column_stack([station, pts[:, 2]]).astype(float)
    out[passage != 0] = np.nan
    return out


def robot_colours(n: int) -> list:
    cmap = matplotlib.colormaps["tab20" if n > 10 else "tab10"]
    return [cmap(i % cmap.N) for i in range(n)]


def fmt_time(t_s: float) -> str:
    if t_s >= 3600:
        return f"{t_s / 3600:.2f} h"
    if t_s >= 120:
        return f"{t_s / 60:.1f} min"
    return f"{t_s:.0f} s"


def setup_plan_axes(ax, cave: Cave) -> float:
    """Cave in plan, filling the panel: y is exaggerated as much as it takes (a 120 m by 4 m
    tube to scale is a line), never squashed. Returns the exaggeration."""
    draw_footprint(ax, cave)
    draw_bases(ax, cave)
    lo, hi = plan_bounds(cave)
    pad = 0.02 * (hi - lo) + 1.0
    lo, hi = lo - pad, hi + pad
    box = ax.get_position()
    w_in, h_in = box.width * ax.figure.get_figwidth(), box.height * ax.figure.get_figheight()
    span = hi - lo
    exag = (span[0] / span[1]) * (h_in / w_in)
    if exag < 1.0:  # taller than the panel: widen x so that the plan is to scale
        grow = span[0] * (1.0 / exag - 1.0) / 2.0
        lo[0], hi[0], exag = lo[0] - grow, hi[0] + grow, 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)" + (f", exaggerated x{exag:.1f}" if exag > 1.05 else ""))
    return float(exag)


def section_limits(cave: Cave, sec: dict) -> tuple[float, float]:
    """z range of the passage itself: the shaft above Base 1 would squash the arcs flat."""
    s = sec["station_m"]
    away = s > cave.spec.skylight_radius_m + 1.0
    floor = sec["floor_z"][away] if away.any() else sec["floor_z"]
    ceiling = sec["ceiling_z"][away] if away.any() else sec["ceiling_z"]
    return float(np.nanmin(floor)) - 0.3, float(np.nanmax(ceiling)) + 0.3


def setup_section_axes(ax, cave: Cave, xmax: float | None = None, sec: dict | None = None):
    p0 = cave.passages[0]
    if sec is None:
        sec = long_section(cave, 0, max(cave.spec.station_step_m, p0.length_m / 3000.0))
    zlo, zhi = section_limits(cave, sec)
    s, f, c = sec["station_m"], sec["floor_z"], sec["ceiling_z"]
    ax.fill_between(s, zlo - 10, f, color=ROCK, lw=0, zorder=0)
    ax.fill_between(s, c, zhi + 100, color=ROCK, lw=0, zorder=0)
    ax.plot(s, f, color=ROCK_EDGE, lw=1.0, label="floor")
    ax.plot(s, c, color="#5b4630", lw=1.0, label="ceiling")
    draw_bases(ax, cave, section=True)
    ax.set_xlim(-2.0, (float(p0.station_m[-1]) if xmax is None else xmax) + 1.0)
    ax.set_ylim(zlo, zhi)
    ax.set_xlabel("station along the main passage (m)")
    ax.set_ylabel("z (m)")
    ax.grid(True, alpha=0.25)
    return sec
