"""Figures of one mission: plan view, long section with hop arcs, timeline, coverage versus
time, and an animation, from a finished `World` or from a saved event log and its cave.

The event log is the source of everything that moves: `MissionReplay.from_log` rebuilds each
robot's activities (exact start and end times, the durations the world logged) and its path
(ballistic arcs between the logged take-off and landing points). What the log does not hold,
the coverage of the walls and the radio links, comes from the World when there is one.

Delivery times: the World keeps, per face, the best delivered resolution but not *when* it was
delivered. `DeliveryRecorder`, called after every world step (the CLI does), copies each image
message (faces, values) before the world forgets it, and with the radio's per-chunk delivery
stamps gives the exact first time each face was imaged and delivered at the target resolution
(to the radio's transport step). Without a recorder, `FaceTimes.approximate` estimates them from
what a finished World still holds, and says so on the figure.

All figures are written atomically (temporary name, then rename) by `save_figure`.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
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
from caveswarm.cave import Cave  # noqa: E402
from caveswarm.physics.body import gravity_mps2  # noqa: E402
from caveswarm.sim.events import EventLog  # noqa: E402
from caveswarm.sim.routes import route  # noqa: E402
from caveswarm.viz.cave_figures import long_section, save_figure  # noqa: E402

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
_LABEL = {"idle": "idle / relaying in place", "waiting": "waiting on the surface"}
_ACTION_ACTIVITY = {
    "descend": "descending",
    "ascend": "ascending",
    "hop": "hopping",
    "travel": "hopping",
    "panorama": "imaging",
    "hold": "holding",
}
_MOVES = ("descend", "ascend", "hop", "travel")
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
_ROCK, _ROCK_EDGE = "#e8dcc8", "#8c7355"
# Points sampled along each hop leg when an arc is drawn or replayed.
_ARC_SAMPLES = 16


# ---------------------------------------------------------------------------------------------
# Replay of the log
# ---------------------------------------------------------------------------------------------
@dataclass
class Interval:
    """One robot's activity from `t0_s` to `t1_s` (s)."""

    robot: int
    activity: str
    t0_s: float
    t1_s: float


@dataclass
class Move:
    """A move that happened: from `p0` to `p1` (m) over [t0_s, t1_s]; `path` (K, 3) and `times`
    (K,) sample it (ballistic arcs for hops, a straight drop for the skylight)."""

    robot: int
    action: str
    t0_s: float
    t1_s: float
    path: np.ndarray
    times: np.ndarray


@dataclass
class MissionReplay:
    """What each robot did and where it was, rebuilt from an event log (see the module doc)."""

    cave: Cave
    n_robots: int
    t_end_s: float
    outcome: str
    intervals: list[Interval]
    moves: list[Move]
    fail_s: np.ndarray  # (N,) time each robot failed, inf if never
    radio_fail_s: np.ndarray  # (N,) time each robot lost its radio, inf if never
    _track: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)

    @classmethod
    def from_log(
        cls,
        log: EventLog,
        cave: Cave,
        n_robots: int | None = None,
        t_end_s: float | None = None,
        travel_hop_m: float = 30.0,
        radius_m: float | None = None,
    ) -> MissionReplay:
        """Rebuild the mission from `log`. Robots start stowed at Base 0, as in the World.

        `travel_hop_m` and `radius_m` must be the World's (its `options.travel_hop_m` and robot
        radius) for the legs of a travel to be placed where the World flew them.
        """
        events = log.events
        n = n_robots if n_robots is not None else 1 + max((e.robot for e in events), default=-1)
        t_end = t_end_s if t_end_s is not None else max((e.t_s for e in events), default=0.0)
        outcome = next((e.outcome for e in reversed(events) if e.action == "mission"), "")
        radius = cave.spec.robot_radius_m if radius_m is None else radius_m
        g = gravity_mps2(cave.spec.body)
        fail_s = np.full(n, np.inf)
        radio_fail_s = np.full(n, np.inf)
        for e in events:
            if e.robot >= 0 and e.action == "robot" and e.outcome == "failed":
                fail_s[e.robot] = min(fail_s[e.robot], e.t_s)
            if e.robot >= 0 and e.action == "radio" and e.outcome == "failed":
                radio_fail_s[e.robot] = min(radio_fail_s[e.robot], e.t_s)

        pos = np.tile(np.asarray(cave.base0, float), (n, 1))
        stowed = np.ones(n, bool)
        open_: dict[int, tuple] = {}  # robot -> (started event, position at start)
        busy_intervals: list[Interval] = []
        moves: list[Move] = []
        status_changes: list[tuple[int, float, str]] = [(i, 0.0, "waiting") for i in range(n)]

        def close(i: int, t1: float, landed: np.ndarray | None) -> None:
            start, p0 = open_.pop(i)
            t0 = start.t_s
            t1 = min(t1, t_end)
            busy_intervals.append(Interval(i, _ACTION_ACTIVITY[start.action], t0, t1))
            if start.action in _MOVES and landed is not None:
                path, times = _move_path(cave, start, p0, landed, g, travel_hop_m, radius, t_end)
                moves.append(Move(i, start.action, t0, times[-1], path, times))
                pos[i] = landed

        for e in events:
            i = e.robot
            if i < 0 or i >= n:
                continue
            if e.outcome == "started" and e.action in _ACTION_ACTIVITY:
                if i in open_:  # defensive: a start without an end closes the previous one
                    close(i, e.t_s, None)
                open_[i] = (e, pos[i].copy())
            elif e.outcome == "done" and i in open_ and open_[i][0].action == e.action:
                landed = np.asarray(e.detail["pos"], float) if "pos" in e.detail else None
                act = e.action
                close(i, e.t_s, landed)
                if act == "descend":
                    stowed[i] = False
                    status_changes.append((i, e.t_s, "idle"))
                elif act == "ascend":
                    stowed[i] = True
                    status_changes.append((i, e.t_s, "waiting"))
            elif e.outcome == "hard_landing" and i in open_:
                # A hard landing that breaks the robot ends the hop without a "done" event, but
                # the World has already put the robot on the ground: at its target, here (the
                # landing point itself is not logged).
                start = open_[i][0]
                target = start.detail.get("target")
                landed = np.asarray(target, float) if target is not None else None
                if math.isfinite(fail_s[i]) and abs(fail_s[i] - e.t_s) < 1e-9:
                    close(i, e.t_s, landed)
            elif e.action == "robot" and e.outcome == "failed":
                if i in open_:
                    # Failed in the middle of an action: the World leaves it where it started.
                    close(i, e.t_s, None)
                status_changes.append((i, e.t_s, "failed"))
        for i in list(open_):  # still busy when the mission ended
            start = open_[i][0]
            end = start.t_s + float(start.detail.get("duration_s", 0.0))
            close(i, min(end, t_end), None)

        intervals = _fill_idle(n, t_end, busy_intervals, status_changes)
        replay = cls(cave, n, float(t_end), outcome, intervals, moves, fail_s, radio_fail_s)
        replay._track = _tracks(n, cave, moves)
        return replay

    def positions_at(self, t_s: float) -> np.ndarray:
        """Robot centres (N, 3) at time `t_s` (m), following the arcs during hops."""
        out = np.empty((self.n_robots, 3))
        for i, (times, path) in enumerate(self._track):
            for k in range(3):
                out[i, k] = np.interp(t_s, times, path[:, k])
        return out

    def status_at(self, t_s: float) -> np.ndarray:
        """Status names (N,) at time `t_s`: stowed, active or failed."""
        out = np.full(self.n_robots, "stowed", dtype=object)
        # Chronologically: a robot may go down and up the shaft more than once.
        for m in sorted(self.moves, key=lambda m: m.t1_s):
            if m.t1_s > t_s:
                break
            if m.action in ("descend", "ascend"):
                out[m.robot] = "active" if m.action == "descend" else "stowed"
        out[self.fail_s <= t_s] = "failed"
        return out

    def time_in_s(self) -> dict[str, np.ndarray]:
        """Seconds per robot (N,) in each timeline activity (comparable to `World.time_in_s`)."""
        out = {a: np.zeros(self.n_robots) for a in ACTIVITY_COLOURS}
        for iv in self.intervals:
            out[iv.activity][iv.robot] += iv.t1_s - iv.t0_s
        return out


def _move_path(cave, start, p0, p1, g, travel_hop_m, radius, t_end):
    """Sampled path (K, 3) and times (K,) of a logged move that ended at `p1`."""
    t0 = start.t_s
    dur = float(start.detail.get("duration_s", 0.0))
    if start.action in ("descend", "ascend"):
        # The shaft: a straight vertical drop (or climb) on the robot's final xy.
        times = np.array([t0, t0 + dur])
        top = np.array([p1[0], p1[1], cave.base0[2]]) if start.action == "descend" else p0
        return np.array([top if start.action == "descend" else p0, p1]), times
    if start.action == "travel":
        legs = int(start.detail.get("legs", 1))
        target = np.asarray(start.detail.get("target", p1), float)
        points = route(cave, p0, target, travel_hop_m, radius)[:legs]
        if len(points) == 0:
            points = p1[None]
        points = np.vstack([points[:-1], p1[None]])
    else:
        points = p1[None]
    return ballistic_path(np.vstack([p0[None], points]), t0, dur, g)


def ballistic_path(
    points: np.ndarray, t0_s: float, duration_s: float, g: float, n: int = _ARC_SAMPLES
) -> tuple[np.ndarray, np.ndarray]:
    """Hops through resting `points` (L+1, 3) in `duration_s` (s) of flight: a parabola per leg.

    A clear approximation of the flown arcs, not the physics' own trajectory: each leg gets a
    share of the logged flight time proportional to the square root of its length (flight time
    at a fixed launch angle goes as sqrt(range)), flies straight in plan at constant speed, and
    rises with the vertical speed that lands it at the next point in that time under gravity
    `g`: z(t) = z0 + vz t - g t^2 / 2, vz = (z1 - z0) / T + g T / 2.
    """
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg[:, :2], axis=1)
    w = np.sqrt(np.maximum(length, 1e-6))
    leg_t = duration_s * w / w.sum()
    s = np.linspace(0.0, 1.0, n)
    paths, times = [points[:1]], [np.array([t0_s])]
    t = t0_s
    for k in range(len(seg)):
        T = max(float(leg_t[k]), 1e-9)
        tt = s[1:] * T
        p = points[k] + seg[k] * s[1:, None]
        vz = seg[k, 2] / T + 0.5 * g * T
        p[:, 2] = points[k, 2] + vz * tt - 0.5 * g * tt**2
        paths.append(p)
        times.append(t + tt)
        t += T
    return np.vstack(paths), np.concatenate(times)


def _fill_idle(n, t_end, busy, status_changes) -> list[Interval]:
    """Busy intervals plus waiting / idle / failed for the time between them."""
    out = list(busy)
    changes_of: list[list] = [[] for _ in range(n)]
    busy_of: list[list] = [[] for _ in range(n)]
    for r, t, st in status_changes:
        changes_of[r].append((t, st))
    for iv in busy:
        busy_of[iv.robot].append((iv.t0_s, iv.t1_s))
    for i in range(n):
        changes = sorted(changes_of[i])
        mine = sorted(busy_of[i])
        # Base state as a step function of time: waiting, idle (in the cave) or failed.
        edges = [t for t, _ in changes] + [t_end]
        for (t0, st), t1 in zip(changes, edges[1:], strict=True):
            t1 = min(t1, t_end)
            if t1 <= t0:
                continue
            if st == "failed":
                out.append(Interval(i, "failed", t0, t_end))
                break
            cursor = t0
            for b0, b1 in mine:
                if b1 <= cursor or b0 >= t1:
                    continue
                if b0 > cursor:
                    out.append(Interval(i, st, cursor, b0))
                cursor = max(cursor, b1)
            if cursor < t1:
                out.append(Interval(i, st, cursor, t1))
    return [iv for iv in out if iv.t1_s > iv.t0_s]


def _tracks(n: int, cave: Cave, moves: list[Move]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per robot, (times, positions) to interpolate: at rest between moves, sampled during."""
    tracks = []
    moves_of: list[list[Move]] = [[] for _ in range(n)]
    for m in moves:
        moves_of[m.robot].append(m)
    for i in range(n):
        times, path = [0.0], [np.asarray(cave.base0, float)]
        for m in sorted(moves_of[i], key=lambda m: m.t0_s):
            times += [m.t0_s, *m.times.tolist()]
            path += [path[-1], *m.path]
        t = np.array(times)
        # np.interp needs non-decreasing times; nudge exact ties so a jump is a jump.
        t = np.maximum.accumulate(t + np.arange(t.size) * 1e-9)
        tracks.append((t, np.array(path)))
    return tracks


# ---------------------------------------------------------------------------------------------
# When each face was imaged and delivered
# ---------------------------------------------------------------------------------------------
class DeliveryRecorder:
    """Call after every `World.step` (e.g. as `run_world`'s progress callback) to keep what
    delivery-versus-time needs: each image message's faces and values (the World drops them
    once delivered) and the moment each face was first imaged at the target resolution."""

    def __init__(self, world: World) -> None:
        self.messages: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        self.imaged_t_s = np.full(world.coverage.n_faces, np.inf)
        self._n_events = 0
        self(world)

    def __call__(self, world: World) -> None:
        new = world.log.events[self._n_events :]
        self._n_events = len(world.log)
        if self._n_events and not any(e.action == "panorama" and e.outcome == "done" for e in new):
            return  # only a finished panorama creates messages or improves the map
        for mid, msg in world.messages.items():
            self.messages.setdefault(mid, msg)
        first = (world.coverage.best_res_mm2_per_px <= world.res_target) & ~np.isfinite(
            self.imaged_t_s
        )
        self.imaged_t_s[first] = world.t


@dataclass
class FaceTimes:
    """Per face (F,): first time imaged and first time delivered to Base 0 at the target
    resolution (s; inf never). `exact` False: an approximation (see `approximate`)."""

    imaged_t_s: np.ndarray
    delivered_t_s: np.ndarray
    exact: bool

    @classmethod
    def from_recorder(cls, world: World, rec: DeliveryRecorder) -> FaceTimes:
        """Exact (to the transport step): the World's own accounting replayed with times."""
        done = _message_completion(world, {m: nb for m, (nb, _, _) in rec.messages.items()})
        delivered = np.full(world.coverage.n_faces, np.inf)
        for mid, (_, faces, vals) in rec.messages.items():
            t = done.get(mid)
            if t is None:
                continue
            good = faces[vals <= world.res_target]
            np.minimum.at(delivered, good, t)
        return cls(rec.imaged_t_s.copy(), delivered, True)

    @classmethod
    def approximate(cls, world: World) -> FaceTimes:
        """From a finished World alone. Imaged: the end of the panorama that gave the face its
        best value (later than the first image at the target when an earlier, coarser one also
        met it). Delivered: when the message of that panorama reached Base 0, or the World's last
        delivery if it did not; so both curves run late, never early."""
        cov = world.coverage
        pano_s = world.rig.panorama_duration_s
        ok = cov.best_res_mm2_per_px <= world.res_target
        imaged = np.where(ok, cov.t_s + pano_s, np.inf)
        done = _message_completion(world)
        rows = world.transport.delivered()
        key = {}
        for mid, src, created in zip(rows["msg_id"], rows["src"], rows["created_s"], strict=True):
            if int(mid) in done:
                key[(int(src), round(float(created), 6))] = done[int(mid)]
        delivered = np.full(cov.n_faces, np.inf)
        got = np.flatnonzero(world.delivered_res <= world.res_target)
        for f in got:
            k = (int(cov.robot[f]) + 2, round(float(cov.t_s[f] + pano_s), 6))
            delivered[f] = key.get(k, world.last_delivery_s)
        return cls(imaged, delivered, False)


def _message_completion(world: World, sizes: dict[int, int] | None = None) -> dict[int, float]:
    """Time (s) each image message was fully delivered to Base 0, from the radio's chunk stamps.

    With `sizes` (bytes per message id): the first moment its delivered bytes reach its size.
    Without: a message the World no longer holds was completed (it forgets a message exactly
    when the last of it arrives), at its last chunk's stamp.
    """
    rows = world.transport.delivered()
    order = np.argsort(rows["delivered_s"], kind="stable")
    got: dict[int, int] = {}
    last: dict[int, float] = {}
    out: dict[int, float] = {}
    for j in order:
        mid = int(rows["msg_id"][j])
        got[mid] = got.get(mid, 0) + int(rows["bytes"][j])
        last[mid] = float(rows["delivered_s"][j])
        if sizes is not None and mid not in out and got[mid] >= sizes.get(mid, math.inf):
            out[mid] = last[mid]
    if sizes is None:
        out = {m: t for m, t in last.items() if m not in world.messages}
    return out


def coverage_curve(
    times: FaceTimes, area_m2: np.ndarray, mask: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_s (K,), imaged fraction (K,), delivered fraction (K,)) of the target faces `mask`,
    area weighted, as step functions of time (starting at t = 0, value 0)."""
    a = area_m2[mask]
    total = max(float(a.sum()), 1e-12)

    def steps(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = t[mask]
        fin = np.isfinite(t)
        order = np.argsort(t[fin], kind="stable")
        return t[fin][order], np.cumsum(a[fin][order]) / total

    ti, fi = steps(times.imaged_t_s)
    td, fd = steps(times.delivered_t_s)
    grid = np.unique(np.concatenate([[0.0], ti, td]))
    imaged = np.concatenate([[0.0], fi])[np.searchsorted(ti, grid, side="right")]
    delivered = np.concatenate([[0.0], fd])[np.searchsorted(td, grid, side="right")]
    return grid, imaged, delivered


# ---------------------------------------------------------------------------------------------
# Shared drawing helpers
# ---------------------------------------------------------------------------------------------
def _time_unit(t_end_s: float) -> tuple[float, str]:
    if t_end_s > 3 * 3600:
        return 3600.0, "h"
    if t_end_s > 180:
        return 60.0, "min"
    return 1.0, "s"


def _plan_exaggeration(cave: Cave) -> float:
    """Vertical (y) exaggeration that keeps a long straight tube readable in plan: a 120 m by
    4 m tube drawn to scale is a line."""
    lo, hi = _plan_bounds(cave)
    span = hi - lo
    return float(np.clip(span[0] / max(span[1], 1e-6) / 6.0, 1.0, 25.0))


def _plan_bounds(cave: Cave) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = cave.footprint.bounds
    return np.array([x0, y0]), np.array([x1, y1])


def _draw_footprint(ax, cave: Cave) -> None:
    fp = cave.footprint
    polys = getattr(fp, "geoms", [fp])
    for poly in polys:
        ax.fill(*poly.exterior.xy, color=_ROCK, ec=_ROCK_EDGE, lw=0.6, zorder=0)
        for ring in poly.interiors:
            ax.fill(*ring.xy, color="white", zorder=0)
    for p in cave.passages:
        ax.plot(p.floor[:, 0], p.floor[:, 1], lw=0.5, ls=":", color=_ROCK_EDGE, zorder=1)
    if len(cave.boulders):
        ax.scatter(
            cave.boulders[:, 0],
            cave.boulders[:, 1],
            s=np.clip(cave.boulders[:, 3] * 20, 2, 40),
            color="#8c8c8c",
            zorder=1,
        )


def _draw_bases(ax, cave: Cave, section: bool = False) -> None:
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


class _WallBands:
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


def _draw_links(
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


def _route_tree(routes) -> set:
    nh = routes.next_hop
    return {tuple(sorted((int(a), int(b)))) for a, b in enumerate(nh) if b >= 0}


def _draw_robots(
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


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
def plan_view(world: World, path: str | os.PathLike) -> Path:
    """Plan view at the end of the mission: the cave, robots by status, radio links (routes to
    Base 0 bold), and the target walls' coverage in bands along each side of the passages
    (delivered to Base 0, imaged only, not imaged); below, coverage along the main passage."""
    from caveswarm.sim.world import STATUS_NAMES

    cave = world.cave
    exag = _plan_exaggeration(cave)
    lo, hi = _plan_bounds(cave)
    span = hi - lo
    width_in = 14.0
    plan_h = float(np.clip(width_in * span[1] * exag / max(span[0], 1e-6), 2.0, 9.0))
    fig = plt.figure(figsize=(width_in, plan_h + 3.4))
    gs = fig.add_gridspec(2, 1, height_ratios=[plan_h + 0.6, 2.4], hspace=0.35)
    ax = fig.add_subplot(gs[0])
    exag = _setup_plan_axes(ax, cave)
    bands = _WallBands(world)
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
    _draw_links(ax, pos[:, :2], links.pairs, _route_tree(routes))
    status = np.array([STATUS_NAMES[s] for s in world.status], dtype=object)
    _draw_robots(ax, world.pos[:, :2], status)
    summ = world.summary()
    ax.set_title(
        f"{world.scenario.name}: plan at t = {_fmt_time(world.t)} ({summ['outcome']}); "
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
    colours = _robot_colours(replay.n_robots)
    hops = [m for m in replay.moves if m.action in ("hop", "travel")]
    arcs = [_section_xy(cave, m.path) for m in hops]
    sec = None
    for ax, xmax in ((axes[0], length), (axes[1], zoom_m)):
        sec = _setup_section_axes(ax, cave, xmax, sec)
        for xy, m in zip(arcs, hops, strict=True):
            ax.plot(xy[:, 0], xy[:, 1], color=colours[m.robot], lw=0.9, alpha=0.85, zorder=3)
        if stops:
            sxy = _section_xy(cave, np.array([q for q, _ in stops]))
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


def _section_xy(cave: Cave, pts: np.ndarray) -> np.ndarray:
    """(station on the main passage, z) of points (K, 3); NaN where not on the main passage."""
    pts = np.asarray(pts, float).reshape(-1, 3)
    station, _, passage = cave.locate(pts)
    out = np.column_stack([station, pts[:, 2]]).astype(float)
    out[passage != 0] = np.nan
    return out


def _robot_colours(n: int) -> list:
    cmap = matplotlib.colormaps["tab20" if n > 10 else "tab10"]
    return [cmap(i % cmap.N) for i in range(n)]


def timeline(replay: MissionReplay, path: str | os.PathLike, title: str = "") -> Path:
    """Per robot, what it was doing over the mission, as coloured bars."""
    n = replay.n_robots
    unit, uname = _time_unit(replay.t_end_s)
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
        or f"what each robot did (mission {replay.outcome or 'log'}, {_fmt_time(replay.t_end_s)})",
        fontsize=11,
    )
    return save_figure(fig, path)


def coverage_vs_time(world: World, times: FaceTimes, path: str | os.PathLike) -> Path:
    """Fraction of the target walls imaged and delivered to Base 0 over the mission, with the
    goal, and the bytes delivered (right axis)."""
    t, imaged, delivered = coverage_curve(times, world.coverage.area_m2, world.target_mask)
    t_end = max(world.t, float(t[-1]) if t.size else 0.0, 1e-9)
    unit, uname = _time_unit(t_end)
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
        label=f"end: {world.outcome or 'running'} at {_fmt_time(world.t)}",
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
    note = "" if times.exact else " (approximate times: see FaceTimes.approximate)"
    ax.set_title(
        f"{world.scenario.name}: coverage at <= {world.res_target:g} mm$^2$/px over time{note}",
        fontsize=11,
    )
    return save_figure(fig, path)


def _fmt_time(t_s: float) -> str:
    if t_s >= 3600:
        return f"{t_s / 3600:.2f} h"
    if t_s >= 120:
        return f"{t_s / 60:.1f} min"
    return f"{t_s:.0f} s"


# ---------------------------------------------------------------------------------------------
# Animation
# ---------------------------------------------------------------------------------------------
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
    exag = _setup_plan_axes(ax, cave)
    ax.set_title("plan" + (f" (y exaggerated x{exag:.1f})" if exag > 1.05 else ""), fontsize=9)
    band_lc, bands = None, None
    if world is not None and times is not None:
        bands = _WallBands(world)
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
    _setup_section_axes(ax2, cave)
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
    link_fn = _link_function(world) if world is not None else None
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
        sxy = _section_xy(cave, p)
        sxy[st == "stowed"] = np.nan  # on the surface: off this view
        dots2.set_offsets(np.nan_to_num(sxy, nan=-1e9))
        dots2.set_facecolors(colours)
        text = f"t = {_fmt_time(t)}"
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


def _setup_plan_axes(ax, cave: Cave) -> float:
    """Cave in plan, filling the panel: y is exaggerated as much as it takes (a 120 m by 4 m
    tube to scale is a line), never squashed. Returns the exaggeration."""
    _draw_footprint(ax, cave)
    _draw_bases(ax, cave)
    lo, hi = _plan_bounds(cave)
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


def _section_limits(cave: Cave, sec: dict) -> tuple[float, float]:
    """z range of the passage itself: the shaft above Base 1 would squash the arcs flat."""
    s = sec["station_m"]
    away = s > cave.spec.skylight_radius_m + 1.0
    floor = sec["floor_z"][away] if away.any() else sec["floor_z"]
    ceiling = sec["ceiling_z"][away] if away.any() else sec["ceiling_z"]
    return float(np.nanmin(floor)) - 0.3, float(np.nanmax(ceiling)) + 0.3


def _setup_section_axes(ax, cave: Cave, xmax: float | None = None, sec: dict | None = None):
    p0 = cave.passages[0]
    if sec is None:
        sec = long_section(cave, 0, max(cave.spec.station_step_m, p0.length_m / 3000.0))
    zlo, zhi = _section_limits(cave, sec)
    s, f, c = sec["station_m"], sec["floor_z"], sec["ceiling_z"]
    ax.fill_between(s, zlo - 10, f, color=_ROCK, lw=0, zorder=0)
    ax.fill_between(s, c, zhi + 100, color=_ROCK, lw=0, zorder=0)
    ax.plot(s, f, color=_ROCK_EDGE, lw=1.0, label="floor")
    ax.plot(s, c, color="#5b4630", lw=1.0, label="ceiling")
    _draw_bases(ax, cave, section=True)
    ax.set_xlim(-2.0, (float(p0.station_m[-1]) if xmax is None else xmax) + 1.0)
    ax.set_ylim(zlo, zhi)
    ax.set_xlabel("station along the main passage (m)")
    ax.set_ylabel("z (m)")
    ax.grid(True, alpha=0.25)
    return sec


def _link_function(world: World):
    """Radio links (pairs) between nodes at any positions, with the World's link model and
    cave; a fresh model for a random one (log-distance fading), so the World is untouched."""
    from caveswarm.radio.links import make_link_model

    radio = world.scenario.radio
    params = dict(radio.params)
    if radio.model == "disk_los":
        params["range_m"] = radio.range_m
    else:
        params["rng"] = np.random.default_rng(world.scenario.seed)
    model = make_link_model(radio.model, **params)

    def links(nodes: np.ndarray, alive: np.ndarray) -> np.ndarray:
        return model(nodes, world.cave, alive=alive).pairs

    return links


# ---------------------------------------------------------------------------------------------
# Everything at once
# ---------------------------------------------------------------------------------------------
FIGURE_NAMES = ("plan.png", "long_section.png", "timeline.png", "coverage_vs_time.png")


def panorama_stops(log: EventLog, replay: MissionReplay) -> list[tuple[np.ndarray, int]]:
    """(position, robot) of each finished panorama, from the replayed positions."""
    out = []
    for e in log.events:
        if e.action == "panorama" and e.outcome == "done" and 0 <= e.robot < replay.n_robots:
            out.append((replay.positions_at(e.t_s)[e.robot], e.robot))
    return out


def mission_figures(
    world: World,
    out_dir: str | os.PathLike,
    recorder: DeliveryRecorder | None = None,
    animation: bool = True,
    max_frames: int = 120,
) -> list[Path]:
    """Write every figure of a finished World into `out_dir`; returns the paths written."""
    out = Path(out_dir)
    replay = MissionReplay.from_log(
        world.log,
        world.cave,
        n_robots=world.n,
        t_end_s=world.t,
        travel_hop_m=world.options.travel_hop_m,
        radius_m=world.robot.radius_m,
    )
    times = (
        FaceTimes.from_recorder(world, recorder)
        if recorder is not None
        else FaceTimes.approximate(world)
    )
    paths = [
        plan_view(world, out / "plan.png"),
        long_section_arcs(replay, out / "long_section.png", panorama_stops(world.log, replay)),
        timeline(
            replay,
            out / "timeline.png",
            title=f"{world.scenario.name}: what each robot did (mission {world.outcome}, "
            f"{_fmt_time(world.t)})",
        ),
        coverage_vs_time(world, times, out / "coverage_vs_time.png"),
    ]
    if animation:
        paths.append(animate(replay, out / "mission.gif", world, times, max_frames=max_frames))
    return paths


__all__ = [
    "ACTIVITY_COLOURS",
    "DeliveryRecorder",
    "FaceTimes",
    "MissionReplay",
    "animate",
    "ballistic_path",
    "coverage_curve",
    "coverage_vs_time",
    "long_section_arcs",
    "mission_figures",
    "plan_view",
    "timeline",
]
