"""A finished mission replayed: what each robot did and where it was, from the event log, and
when each face was imaged and delivered, from the World.

`MissionReplay.from_log` rebuilds each robot's activities (exact start and end times, the
durations the World logged) and its path (ballistic arcs between the logged take-off and
landing points) from an `EventLog`, saved or not, so figures and the 3D viewer can be drawn
without simulating the mission again. The activity names and which action is which activity
are the World's own (`sim.world.ACTIVITIES`), so the replay's seconds per activity are the
World's `time_in_s`.

`FaceTimes.from_world` reads the moments the World stamps itself: the first time each face was
imaged at the target resolution, and the first time it was delivered to Base 0 at it (the end
of the transport step that completed the face's message). `coverage_curve` turns them into the
imaged and delivered fractions over time.

`replay_links(world)` gives radio links between nodes at any positions with the World's own
link model (a copy: a model that draws random fading draws from a copy of the World's radio
stream, so the World is untouched).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from caveswarm.cave import Cave
from caveswarm.physics.ballistics import aim_vz_mps, arc_z_m
from caveswarm.physics.body import gravity_mps2
from caveswarm.sim.actions import ACT_NAMES, Act
from caveswarm.sim.activity import ACTIVITIES, ACTIVITY_OF
from caveswarm.sim.events import EventLog
from caveswarm.sim.routes import route

if TYPE_CHECKING:
    from collections.abc import Callable

    from caveswarm.sim.world import World

# Activity of each action while it runs (the World's table: `sim.activity.ACTIVITY_OF`).
_ACTION_ACTIVITY = {ACT_NAMES[a]: ACTIVITIES[ACTIVITY_OF[a]] for a in Act if a > Act.IDLE}
# Actions that end somewhere else.
_MOVES = tuple(ACT_NAMES[a] for a in (Act.DESCEND, Act.ASCEND, Act.HOP, Act.TRAVEL))
# Points sampled along each hop leg when an arc is replayed.
ARC_SAMPLES = 16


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

    @classmethod
    def from_world(
        cls, world: World, log: EventLog | None = None, t_end_s: float | None = None
    ) -> MissionReplay:
        """The replay of `world`'s mission (or of `log`, a saved log of a mission of the same
        scenario, up to `t_end_s`), placed with the World's travel legs and robot radius."""
        return cls.from_log(
            world.log if log is None else log,
            world.cave,
            n_robots=world.n,
            t_end_s=world.t if t_end_s is None else t_end_s,
            travel_hop_m=world.options.travel_hop_m,
            radius_m=world.robot.radius_m,
        )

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
        out = {a: np.zeros(self.n_robots) for a in ACTIVITIES}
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
    points: np.ndarray, t0_s: float, duration_s: float, g: float, n: int = ARC_SAMPLES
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
        vz = aim_vz_mps(seg[k, 2], T, g)
        p[:, 2] = arc_z_m(points[k, 2], vz, tt, g)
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
@dataclass
class FaceTimes:
    """Per face (F,): first time imaged and first time delivered to Base 0 at the target
    resolution (s; inf never). `exact` is False only for times a record of an earlier version
    estimated (`viz.viewer.FaceRecord` keeps the flag)."""

    imaged_t_s: np.ndarray
    delivered_t_s: np.ndarray
    exact: bool = True

    @classmethod
    def from_world(cls, world: World) -> FaceTimes:
        """The times the World stamped (exact to its transport step)."""
        return cls(world.imaged_t_s.copy(), world.delivered_t_s.copy(), True)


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


def panorama_stops(log: EventLog, replay: MissionReplay) -> list[tuple[np.ndarray, int]]:
    """(position, robot) of each finished panorama, from the replayed positions."""
    out = []
    for e in log.events:
        if e.action == "panorama" and e.outcome == "done" and 0 <= e.robot < replay.n_robots:
            out.append((replay.positions_at(e.t_s)[e.robot], e.robot))
    return out


# ---------------------------------------------------------------------------------------------
# Radio links at replayed positions
# ---------------------------------------------------------------------------------------------
def replay_links(world: World) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """`links(nodes (K, 3), alive (K,)) -> pairs (L, 2)`: radio links between nodes at any
    positions, with the World's link model and cave (rock falls are not cut)."""
    model = copy.deepcopy(world.link_model)
    cave = world.cave

    def links(nodes: np.ndarray, alive: np.ndarray) -> np.ndarray:
        return model(nodes, cave, alive=alive).pairs

    return links


__all__ = [
    "ARC_SAMPLES",
    "FaceTimes",
    "Interval",
    "MissionReplay",
    "Move",
    "ballistic_path",
    "coverage_curve",
    "panorama_stops",
    "replay_links",
]
