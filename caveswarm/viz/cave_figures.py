"""Preview of a cave: plan view (footprint, centrelines, boulders, bases) and long section."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from caveswarm.atomic import atomic_write  # noqa: E402
from caveswarm.cave import Cave  # noqa: E402


def save_figure(fig: plt.Figure, path: str | os.PathLike) -> Path:
    """Write a figure to a temporary name and rename it, so no half-written file is left."""
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight"), None)
    finally:
        plt.close(fig)


def long_section(cave: Cave, passage: int = 0, step_m: float = 0.5) -> dict[str, np.ndarray]:
    """Floor and ceiling heights along a passage's centreline (m), from the mesh itself."""
    p = cave.passages[passage]
    s = np.arange(p.station_m[0], p.station_m[-1], step_m)
    xy = np.stack(
        [np.interp(s, p.station_m, p.floor[:, 0]), np.interp(s, p.station_m, p.floor[:, 1])], axis=1
    )
    return {"station_m": s, "floor_z": cave.floor_z(xy), "ceiling_z": cave.ceiling_z(xy)}


def cave_preview(cave: Cave, path: str | os.PathLike) -> Path:
    """Plan view and long section of the main passage, written to `path` (PNG, PDF, SVG)."""
    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 1, height_ratios=[2.2, 1.0], hspace=0.25)
    ax = fig.add_subplot(grid[0])
    fp = cave.footprint
    ax.fill(*fp.exterior.xy, color="#d9cbb5", label="footprint")
    for ring in fp.interiors:
        ax.fill(*ring.xy, color="white")
    for k, p in enumerate(cave.passages):
        ax.plot(
            p.floor[:, 0],
            p.floor[:, 1],
            lw=0.8,
            color="#6b4f2c" if k else "#3b2a14",
            label="centreline" if k == 0 else None,
        )
    if len(cave.boulders):
        ax.scatter(
            cave.boulders[:, 0],
            cave.boulders[:, 1],
            s=np.clip(cave.boulders[:, 3] * 30, 2, 60),
            color="#555",
            label=f"boulders ({len(cave.boulders)})",
            zorder=3,
        )
    ax.scatter(
        *cave.base1[:2],
        marker="^",
        s=60,
        color="tab:red",
        zorder=4,
        label="skylight (Base 0 above, Base 1 at its foot)",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{cave.spec.body} cave, seed {cave.seed}: plan view")
    ax.legend(loc="upper right", fontsize=8)

    sec = long_section(cave, 0, max(cave.spec.station_step_m, cave.passages[0].length_m / 4000))
    ax2 = fig.add_subplot(grid[1])
    s, f, c = sec["station_m"], sec["floor_z"], sec["ceiling_z"]
    ax2.fill_between(s, f, c, color="#d9cbb5", lw=0)
    ax2.plot(s, f, color="#3b2a14", lw=0.8, label="floor")
    ax2.plot(s, c, color="#6b4f2c", lw=0.8, label="ceiling")
    ax2.plot(
        s,
        np.interp(s, cave.passages[0].station_m, cave.passages[0].points[:, 2]),
        ls=":",
        color="k",
        lw=0.7,
        label="centreline",
    )
    ax2.scatter([0.0, 0.0], [cave.base1[2], cave.base0[2]], marker="^", color="tab:red", zorder=4)
    ax2.annotate(
        "Base 0", (0.0, cave.base0[2]), xytext=(8, -4), textcoords="offset points", fontsize=8
    )
    ax2.annotate(
        "Base 1", (0.0, cave.base1[2]), xytext=(8, 2), textcoords="offset points", fontsize=8
    )
    ax2.set_xlabel("station along the main passage (m)")
    ax2.set_ylabel("z (m)")
    ax2.set_title("long section (skylight shaft at station 0)")
    ax2.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path)
