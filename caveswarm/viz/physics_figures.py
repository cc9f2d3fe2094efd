"""Figures of the physics layer: attitude (paper Figure 7), navigation function (Figure 8), and a
side view of a hop sequence in the `paper` cave (like the paper's trajectory figure).

Each figure function takes an output directory and returns the files it wrote. Files are
written under a temporary name and renamed, so no partial figure is left behind.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from caveswarm.atomic import atomic_write  # noqa: E402

FigureFn = Callable[[Path], list[Path]]


def _save(fig, out_dir: Path, name: str) -> Path:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        return atomic_write(
            out_dir / name, lambda tmp: fig.savefig(tmp, dpi=120, format="png"), None
        )
    finally:
        plt.close(fig)


def fig7_attitude(out_dir: Path) -> list[Path]:
    """Euler angles and body rates under the PD law of eq. 4 (wheel-torque sign), paper test
    case e_des = (0.27, 0.25, 0.07) rad from rest at zero."""
    from caveswarm.physics.attitude import settling_time_s, simulate_attitude

    e_des = np.array([0.27, 0.25, 0.07])
    r = simulate_attitude(e_des, t_end_s=8.0)
    t = r["t_s"]
    ts = float(settling_time_s(t, r["e_rad"], e_des)[0])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    names = ("roll phi", "pitch theta", "yaw psi")
    for i, (name, col) in enumerate(zip(names, ("C0", "C1", "C2"), strict=True)):
        a1.plot(t, r["e_rad"][:, 0, i], color=col, label=name)
        a1.axhline(e_des[i], color=col, ls=":", lw=0.8)
        a2.plot(t, r["w_radps"][:, 0, i], color=col, label=("p", "q", "r")[i])
    a1.axvline(ts, color="k", ls="--", lw=0.8, label=f"settled ({ts:.1f} s, 5 mrad)")
    a1.set(xlabel="time (s)", ylabel="Euler angle (rad)", title="Euler angles (eq. 4 PD)")
    a2.set(xlabel="time (s)", ylabel="body rate (rad/s)", title="Angular velocity")
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    return [_save(fig, out_dir, "fig7_attitude.png")]


def fig8_navigation(out_dir: Path) -> list[Path]:
    """Contours of the Rimon-Koditschek navigation function (k = 4, r0 = 1), the four
    obstacles of Figure 8, and the gradient-flow trajectory from start to goal."""
    from caveswarm.navigation import (
        FIG8_GOAL,
        FIG8_START,
        fig8_world,
        gradient_flow,
        navfunc,
        path_clearance,
    )

    w = fig8_world()
    path, ok = gradient_flow(w, FIG8_START)
    xs = np.linspace(-1.0, 1.0, 301)
    X, Y = np.meshgrid(xs, xs)
    q = np.column_stack([X.ravel(), Y.ravel()])
    Z = navfunc(w, q).reshape(X.shape)
    Z = np.where(w.free(q).reshape(X.shape), Z, np.nan)
    fig, ax = plt.subplots(figsize=(5.6, 5.2), constrained_layout=True)
    # phi crowds towards 1 away from the goal: add levels geometrically close to 1.
    levels = np.concatenate([np.linspace(0.02, 0.9, 12), 1.0 - np.geomspace(0.08, 1e-4, 10)])
    ax.contour(X, Y, Z, levels=levels, cmap="viridis", linewidths=0.7)
    for c, rad in zip(w.centres, w.radii, strict=True):
        ax.add_patch(plt.Circle(c, rad, color="0.6"))
    ax.add_patch(plt.Circle((0, 0), w.r0, fill=False, color="0.3"))
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    ax.plot(path[:, 0], path[:, 1], "k-", lw=1.6, label=f"path {length:.2f}")
    ax.plot(*FIG8_START, "ko", label="start")
    ax.plot(*FIG8_GOAL, "k*", ms=12, label="goal" + ("" if ok else " (not reached)"))
    ax.set(
        aspect="equal",
        xlim=(-1.05, 1.05),
        ylim=(-1.05, 1.05),
        title=f"Navigation function, k = 4 (min clearance {path_clearance(w, path):.2f})",
    )
    ax.legend(loc="lower right", fontsize=8)
    return [_save(fig, out_dir, "fig8_navigation.png")]


def hop_side_view(out_dir: Path, length_m: float = 150.0, seed: int = 7) -> list[Path]:
    """Side view (station vs height) of a drop down the skylight and a sequence of hops of
    growing length along the `paper` cave, with floor and ceiling, planned by `plan_hops`."""
    from caveswarm.cave import generate, preset
    from caveswarm.physics.ballistics import arc_points
    from caveswarm.physics.body import gravity_mps2
    from caveswarm.physics.hop_plan import rest_position
    from caveswarm.physics.hop_planner import plan_hops

    cave = generate(preset("paper", length_m=length_m), seed=seed)
    g = gravity_mps2(cave.spec.body)
    r = 0.15
    stations = np.cumsum([0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 30.0])
    stations = stations[stations < length_m - 5]
    xy = cave.floor_point(stations, 0)[:, :2]
    pos = rest_position(cave, xy, r)
    plan = plan_hops(cave, pos[:-1], pos[1:])
    ok = plan.feasible
    pts = arc_points(plan.start[ok], plan.v0_vec[ok], plan.t_flight_s[ok], g, 80)
    main = cave.passages[0]
    sel = main.station_m <= stations[-1] + 5
    ceil = cave.ceiling_z(main.points[sel, :2])
    fig, ax = plt.subplots(figsize=(11, 3.6), constrained_layout=True)
    ax.fill_between(main.station_m[sel], main.floor[sel, 2] - 1.0, main.floor[sel, 2], color="0.55")
    ax.fill_between(main.station_m[sel], ceil, ceil + 1.0, color="0.55")
    ax.plot(main.station_m[sel], main.floor[sel, 2], "k-", lw=0.8)
    ax.plot(main.station_m[sel], ceil, "k-", lw=0.8)
    ax.plot([0, 0], [cave.base0[2], cave.base1[2]], "C3--", lw=1.0, label="skylight descent")
    for k, arc in enumerate(pts):
        st, _, _ = cave.locate(arc)
        ax.plot(st, arc[:, 2], "C0-", lw=1.2, label="hops (robot centre)" if k == 0 else None)
    st_pos, _, _ = cave.locate(pos)
    ax.plot(st_pos, pos[:, 2], "ko", ms=3, label="landing sites")
    for i in np.flatnonzero(ok):
        mid = 0.5 * (st_pos[i] + st_pos[i + 1])
        ax.annotate(
            f"{plan.t_flight_s[i]:.1f} s\n{plan.dv_total_mps[i]:.1f} m/s",
            (mid, plan.start[i, 2] + plan.apex_m[i]),
            fontsize=7,
            ha="center",
            va="bottom",
        )
    ax.set(
        xlabel="station along the main tube (m)",
        ylabel="height (m)",
        title=f"Hops in the paper cave ({cave.spec.width_m:g} m x {cave.spec.height_m:g} m, "
        f"g = {g} m/s^2): flight time and delta-v incl. braking",
        ylim=(-1.0, max(cave.base0[2], 3.0) + 1.0),
    )
    ax.legend(loc="upper right", fontsize=8)
    return [_save(fig, out_dir, "hop_side_view.png")]


#: Figures of this layer, in the order `caveswarm figures` writes them.
PHYSICS_FIGURES: list[FigureFn] = [fig7_attitude, fig8_navigation, hop_side_view]
