"""The animation of one mission: plan (robots, radio links, wall coverage) and long section
(robots on their arcs) at evenly spaced times, as a GIF (Pillow) or an MP4 (ffmpeg).

Positions and statuses come from `sim.replay.MissionReplay`, the links from the World's own
link model (`sim.replay.replay_links`), the wall coverage from the World's face times; this
module only draws. Written atomically (`caveswarm.atomic`).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from caveswarm.atomic import atomic_write  # noqa: E402
from caveswarm.sim.replay import FaceTimes, MissionReplay, coverage_curve, replay_links  # noqa: E402
from caveswarm.viz.mission_draw import (  # noqa: E402
    COVER_COLOURS,
    STATUS_STYLE,
    WallBands,
    fmt_time,
    section_xy,
    setup_plan_axes,
    setup_section_axes,
)

if TYPE_CHECKING:
    from caveswarm.sim.world import World


def animate(
    replay: MissionReplay,
    path: str | os.PathLike,
    world: World | None = None,
    times: FaceTimes | None = None,
    max_frames: int = 120,
    fps: int = 10,
    dpi: int = 90,
) -> Path:
    """The mission replayed: plan (robots, radio links, wall coverage) and long section (robots
    on their arcs), at `max_frames` evenly spaced times, so a long mission renders as fast as a
    short one. GIF (Pillow) for .gif; MP4 (ffmpeg) for .mp4 when ffmpeg exists.

    Links need the World's radio model (drawn when `world` is given); wall coverage needs
    `times` as well. Written to a temporary name, then renamed.
    """
    out = Path(path)
    mp4 = out.suffix.lower() == ".mp4"
    if mp4 and shutil.which("ffmpeg") is None:
        from caveswarm.errors import ConfigError

        raise ConfigError("animation", str(out), "MP4 needs ffmpeg on PATH; use .gif")
    cave = replay.cave
    n_frames = int(max(2, max_frames))
    frame_t = np.linspace(0.0, replay.t_end_s, n_frames)
    fig = plt.figure(figsize=(10.0, 5.6))
    gs = fig.add_gridspec(
        2, 1, height_ratios=[1.15, 1.0], hspace=0.42, left=0.07, right=0.83, top=0.9, bottom=0.1
    )
    ax, ax2 = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
    exag = setup_plan_axes(ax, cave)
    ax.set_title("plan" + (f" (y exaggerated x{exag:.1f})" if exag > 1.05 else ""), fontsize=9)
    band_lc, bands = None, None
    if world is not None and times is not None:
        bands = WallBands(world)
        band_lc = LineCollection(
            bands.segments, linewidths=3.0, capstyle="butt", zorder=2, animated=True
        )
        ax.add_collection(band_lc)
    link_lc = LineCollection(
        [], colors="#0072b2", linewidths=1.0, zorder=3, alpha=0.8, animated=True
    )
    ax.add_collection(link_lc)
    zeros = np.zeros(replay.n_robots)
    dots = ax.scatter(zeros, zeros, s=30, ec="k", lw=0.4, zorder=5, animated=True)
    setup_section_axes(ax2, cave)
    ax2.set_title("long section of the main passage", fontsize=9)
    dots2 = ax2.scatter(zeros, zeros, s=22, ec="k", lw=0.3, zorder=5, animated=True)
    # One scatter per panel: colour tells the status (markers cannot change per frame).
    handles = [
        Line2D([], [], marker="o", ls="", color=c, mec="k", label=lab.split(" (")[0])
        for _, c, lab in STATUS_STYLE.values()
    ]
    if world is not None:
        handles.append(Line2D([], [], color="#0072b2", label="radio link"))
    if bands is not None:
        handles += [Patch(color=c, label=f"wall {k}") for k, c in COVER_COLOURS.items()]
    fig.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(0.84, 0.9), fontsize=8, frameon=False
    )
    title = fig.text(0.45, 0.955, "", ha="center", fontsize=10, animated=True)
    status_colour = {k: v[1] for k, v in STATUS_STYLE.items()}
    link_fn = replay_links(world) if world is not None else None
    if times is not None and world is not None:
        ct, ci, cd = coverage_curve(times, world.coverage.area_m2, world.target_mask)
    base = np.vstack([cave.base0, cave.base1])
    dynamic = [a for a in (band_lc, link_lc, dots, dots2, title) if a is not None]

    def update(k: int) -> None:
        t = float(frame_t[k])
        p = replay.positions_at(t)
        st = replay.status_at(t)
        colours = [status_colour[x] for x in st]
        dots.set_offsets(p[:, :2])
        dots.set_facecolors(colours)
        sxy = section_xy(cave, p)
        sxy[st == "stowed"] = np.nan  # on the surface: off this view
        dots2.set_offsets(np.nan_to_num(sxy, nan=-1e9))
        dots2.set_facecolors(colours)
        text = f"t = {fmt_time(t)}"
        if link_fn is not None:
            nodes = np.vstack([base, p])
            alive = np.concatenate([[True, True], (st != "failed") & (replay.radio_fail_s > t)])
            pairs = link_fn(nodes, alive)
            link_lc.set_segments(nodes[pairs][:, :, :2] if len(pairs) else [])
        if band_lc is not None:
            band_lc.set_colors(
                bands.colours(bands.states(times.imaged_t_s <= t, times.delivered_t_s <= t))
            )
            j = max(int(np.searchsorted(ct, t, side="right")) - 1, 0)
            text += f"    imaged {ci[j]:.0%}    delivered to Base 0 {cd[j]:.0%}"
        text += (
            f"    robots in the cave {int((st == 'active').sum())}, "
            f"failed {int((st == 'failed').sum())}"
        )
        title.set_text(text)

    def write(tmp: Path) -> None:
        if mp4:
            _save_mp4(fig, update, n_frames, str(tmp), fps, dpi)
        else:
            _save_gif(fig, update, dynamic, n_frames, str(tmp), fps, dpi)

    try:  # as `save_figure`: no half-written animation is left
        return atomic_write(out, write, None)
    finally:
        plt.close(fig)


def _save_gif(fig, update, dynamic, n_frames: int, path: str, fps: int, dpi: int) -> None:
    """Blitted frames: the static figure (cave, axes, text) is drawn once; each frame redraws
    only the moving artists onto a copy of it (a full redraw costs ~0.15 s a frame). Assembled
    with Pillow, as matplotlib's PillowWriter does."""
    from PIL import Image

    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for k in range(n_frames):
        update(k)
        canvas.restore_region(background)
        for artist in dynamic:
            artist.axes.draw_artist(artist) if artist.axes else fig.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        # An adaptive palette per frame keeps the cave's pale colours apart.
        frames.append(Image.fromarray(rgba[:, :, :3].copy()).quantize(colors=128))
    frames[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=int(1000 / fps),
        loop=0,
        disposal=1,
    )


def _save_mp4(fig, update, n_frames: int, path: str, fps: int, dpi: int) -> None:
    from matplotlib.animation import FFMpegWriter

    for artist in fig.findobj(lambda a: a.get_animated()):
        artist.set_animated(False)
    writer = FFMpegWriter(fps=fps)
    with writer.saving(fig, path, dpi):
        for k in range(n_frames):
            update(k)
            writer.grab_frame()


__all__ = ["animate"]
