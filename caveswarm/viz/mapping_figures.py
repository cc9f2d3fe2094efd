"""Mapping figures: Table 4 against the paper, the paper's Figure 10, the unrolled-wall coverage.

All figures use matplotlib's Agg backend and are written atomically (temporary name in the same
directory, then rename), so a failed run leaves no half-written file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib
import matplotlib.colors
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from caveswarm.atomic import atomic_write  # noqa: E402
from caveswarm.errors import ConfigError  # noqa: E402
from caveswarm.mapping.camera import CameraModel  # noqa: E402
from caveswarm.mapping.feasibility import (  # noqa: E402
    PAPER_LENGTHS_M,
    PAPER_MAP_TIME_MIN,
    PAPER_RES_MM2_PER_PX,
    Table4,
)

if TYPE_CHECKING:
    from caveswarm.mapping.coverage import CoverageMap

_STYLES = {"paper_fit": "-", "eq9_literal": "--", "simulated": ":"}


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 150) -> Path:
    """Save `fig` to `path` atomically; ConfigError for an unknown file type."""
    out = Path(path)
    fmt = out.suffix.lstrip(".").lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        plt.close(fig)
        raise ConfigError("--plot", str(path), f"file type must be one of {', '.join(supported)}")
    if not out.parent.exists():
        plt.close(fig)
        raise ConfigError("--plot", str(path), "its directory must exist")
    try:
        return atomic_write(
            out, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight"), "--plot"
        )
    finally:
        plt.close(fig)


def plot_table4(tab: Table4, path: str | os.PathLike[str]) -> Path:
    """Map time (min) against resolution (mm^2/px), one colour per cave length.

    Lines: each model of the table; markers: the paper's Table 4 where it has the length.
    """
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    order = np.argsort(tab.res_mm2_per_px)
    res = tab.res_mm2_per_px[order]
    for j, d in enumerate(tab.lengths_m):
        c = colours[j % len(colours)]
        for m in tab.models:
            if not m.available:
                continue
            t = tab.map_time_min[m.name][order, j]
            ax.plot(res, t, _STYLES.get(m.name, "-."), color=c, lw=1.5)
        k = np.flatnonzero(np.isclose(PAPER_LENGTHS_M, d))
        if k.size:
            ax.plot(PAPER_RES_MM2_PER_PX, PAPER_MAP_TIME_MIN[:, k[0]], "o", color=c, ms=5)
        ax.plot([], [], "s", color=c, label=f"{d / 1000:g} km ({tab.robots[j]} robots)")
    for m in tab.models:
        if m.available:
            ax.plot([], [], _STYLES.get(m.name, "-."), color="0.3", label=m.name)
    ax.plot([], [], "o", color="0.3", label="paper, Table 4")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Label the resolutions themselves: "2 x 10^1" is unkind to a reader of mm^2 per pixel.
    ax.set_xticks(res, [f"{r:g}" for r in res])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_xlabel("resolution (mm$^2$ per pixel; the paper's 'mm/pixel')")
    ax.set_ylabel("map time (min)")
    ax.set_title("Time to map a 3 m x 4 m lava tube on Mars: paper vs models")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    return save_figure(fig, path)


def figure10_resolution_vs_depth(
    path: str | os.PathLike[str], camera: CameraModel | None = None, max_depth_m: float = 8.0
) -> Path:
    """The paper's Figure 10: resolution (eq. 6, mm^2 per pixel) against depth, f = 2.5 mm.

    Marks the six resolutions of Table 4 at their camera ranges.
    """
    cam = camera or CameraModel()
    depth = np.linspace(0.0, max_depth_m, 200)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(depth, cam.res_mm2_per_px(depth), color="C0", lw=2, label="eq. 6")
    rng = cam.range_m(PAPER_RES_MM2_PER_PX)
    ax.plot(rng, PAPER_RES_MM2_PER_PX, "o", color="C3", label="Table 4 resolutions")
    for r, d in zip(PAPER_RES_MM2_PER_PX, rng, strict=True):
        ax.annotate(f"{r:g} at {d:.3f} m", (d, r), textcoords="offset points", xytext=(-70, 4))
    ax.set_xlabel("depth D (m)")
    ax.set_ylabel("resolution (mm$^2$ per pixel)")
    ax.set_title(
        f"Resolution vs depth: {cam.n_h_px}x{cam.n_v_px} px, "
        f"{cam.fov_h_deg:g}x{cam.fov_v_deg:g} deg, f = {cam.focal_length_m * 1e3:g} mm"
    )
    ax.grid(True, alpha=0.3)
    ax.legend()
    return save_figure(fig, path)


def plot_unrolled_coverage(
    cov: CoverageMap,
    path: str | os.PathLike[str],
    passage: int = 0,
    bin_m: float = 0.5,
    bin_deg: float = 7.5,
    thresholds_mm2_per_px: tuple[float, ...] = (5.0, 20.0, 80.0),
    profile_bin_m: float = 1.0,
) -> Path:
    """The wall unrolled along the passage, coloured by best resolution, and its profile.

    Top: station (m) by angle around the section (0 floor, 90 left wall, 180 ceiling, 270 right
    wall), each cell the worst best-resolution of its faces (mm^2/px, log colour), grey where
    unmapped. Bottom: fraction of wall area mapped at or better than each threshold, per
    `profile_bin_m` of station.
    """
    s_edges, a_edges, grid = cov.unrolled(bin_m=bin_m, bin_deg=bin_deg, passage=passage)
    length = float(s_edges[-1] - s_edges[0])
    width_in = float(np.clip(4.0 + length / 25.0, 8.0, 18.0))
    fig = plt.figure(figsize=(width_in, 6.5))
    gs = fig.add_gridspec(2, 2, height_ratios=[2, 1], width_ratios=[60, 1], hspace=0.12)
    ax = fig.add_subplot(gs[0, 0])
    ax2 = fig.add_subplot(gs[1, 0], sharex=ax)
    cax = fig.add_subplot(gs[0, 1])
    # Grey: unmapped cells (inf) and cells with no face (NaN) alike.
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    shown = np.where(np.isfinite(grid), grid, np.nan)
    lo = max(float(np.nanmin(shown)) if np.isfinite(shown).any() else 1.0, 0.1)
    norm = matplotlib.colors.LogNorm(vmin=lo, vmax=cov.max_res_mm2_per_px)
    mesh = ax.pcolormesh(s_edges, a_edges, np.ma.masked_invalid(shown), cmap=cmap, norm=norm)
    fig.colorbar(mesh, cax=cax, label="best resolution (mm$^2$/px)")
    ax.set_yticks([0, 90, 180, 270, 360], ["floor", "left", "ceiling", "right", "floor"])
    ax.set_ylabel("around the section")
    ax.tick_params(labelbottom=False)
    ax.set_title(
        f"Wall coverage, passage {passage} ({cov.criterion} criterion; grey: not mapped at "
        f"<= {cov.max_res_mm2_per_px:g} mm$^2$/px)"
    )
    for r in thresholds_mm2_per_px:
        edges, frac = cov.profile(r, bin_m=profile_bin_m, passage=passage)
        ax2.step(edges, frac, where="post", label=f"<= {r:g} mm$^2$/px")
    ax2.set_ylim(0.0, 1.02)
    ax2.set_xlabel("station along the passage (m)")
    ax2.set_ylabel("wall area fraction")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    return save_figure(fig, path)


def figure_table4(path: str | os.PathLike[str]) -> Path:
    """Map time against resolution for the paper's four lengths, paper_fit and eq9_literal."""
    from caveswarm.mapping.feasibility import table4

    return plot_table4(table4(), path)


def figure_unrolled_paper_cave(path: str | os.PathLike[str], length_m: float = 120.0) -> Path:
    """Unrolled-wall coverage of a `paper` cave after one panorama every 2R at 20 mm^2/px
    (the stops eq. 8 plans), robots on the floor on the centreline."""
    from caveswarm.cave import generate, preset
    from caveswarm.mapping import coverage

    cave = generate(preset("paper", length_m=length_m), seed=0)
    cov = coverage.CoverageMap(cave, max_res_mm2_per_px=80.0)
    step_m = 2.0 * float(cov.rig.camera.range_m(20.0))
    stations = np.arange(step_m / 2.0, length_m - step_m / 2.0, step_m)
    pos = cave.floor_point(stations)
    pos[:, 2] += cave.spec.robot_radius_m
    cov.capture(pos, 0.0, t_s=np.arange(stations.size) * 60.0)
    return plot_unrolled_coverage(cov, path)


FIGURES = {
    "table4_map_time": figure_table4,
    "fig10_resolution_vs_depth": figure10_resolution_vs_depth,
    "coverage_unrolled_wall": figure_unrolled_paper_cave,
}
"""Figures for `caveswarm figures`: name -> function(path) -> Path."""
