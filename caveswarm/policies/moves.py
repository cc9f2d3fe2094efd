"""Where to take panoramas: the imaging plans shared by the scripted policies."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from caveswarm.sim.reach import faces_seen_from, rig_sees
from caveswarm.sim.routes import resting_point


def sweep_key(world) -> np.ndarray:
    """Per face, the main-passage station at which a team moving out from the skylight meets
    it: its own station on the main passage, its branch's junction station on a branch."""
    station, _, passage = world.cave.locate(world.coverage.centroids)
    junction = np.array([0.0 if p.parent is None else p.junction_station_m
                         for p in world.cave.passages])
    return np.where(passage == 0, station, junction[passage])


class StopPlanner:
    """Chooses panorama stops so that every target face gets imaged from some stop.

    Faces are swept in the order a team moving out from the skylight meets them: along the main
    passage by station, and each branch right after the main-passage faces before its junction.
    The first open face (not imaged at the target resolution, not yet tried) is the frontier.
    The candidate stops are the world's resting lattice points near it that could image it
    (`sim.reach`); the one that could image the most open target area is the next stop.
    Faces a finished panorama could have imaged are never the frontier again, so the sweep
    always moves on, even past faces that occlusion hides.
    """

    def __init__(self, world, region: np.ndarray | None = None):
        cov, cave = world.coverage, world.cave
        self.world = world
        self.range_m = cov.range_m
        mask = world.target_mask if region is None else world.target_mask & region
        faces = np.flatnonzero(mask)
        station, _, passage = cave.locate(cov.centroids[faces])
        junction = np.array([0.0 if p.parent is None else p.junction_station_m
                             for p in cave.passages])
        main_key = np.where(passage == 0, station, junction[passage])
        order = np.lexsort((station, passage, main_key))
        self.faces, self.station, self.passage = faces[order], station[order], passage[order]
        self.centroids = cov.centroids[self.faces]
        self.tree = cKDTree(self.centroids)
        self.tried = np.zeros(self.faces.size, bool)
        self.area = cov.area_m2[self.faces]
        self.rest = world.rest_points
        self.rest_tangent = world.rest_tangents
        self.rest_tree = cKDTree(self.rest)
        self.banned = np.zeros(len(self.rest), bool)  # stops found out of reach
        self._frontier: int | None = None
        self._stop: int | None = None

    def _seen(self, points: np.ndarray, tangents: np.ndarray) -> list[np.ndarray]:
        """For each resting point, the target faces (indices into self.faces) it could image."""
        w = self.world
        return [faces_seen_from(w.rig, self.range_m, points[i:i + 1], tangents[i:i + 1],
                                self.centroids, self.tree) for i in range(len(points))]

    def mark_done(self, position: np.ndarray) -> None:
        """Faces a finished panorama could have imaged leave the frontier, and so does the
        frontier face it was for (the robot stops near, not exactly at, the planned point)."""
        pos = np.atleast_2d(position)
        self.tried[self._seen(pos, self.world.tangent_at(pos))[0]] = True
        if self._frontier is not None:
            self.tried[self._frontier] = True

    def give_up_stop(self) -> None:
        """The last stop returned cannot be reached (refused hops, no radio reach): it is never
        offered again, and the faces it was for are imaged from another stop, or skipped when
        no other stop sees them. (Marking only the faces seen from where the robot stood left
        the same stop the best one for the next open face, and a mapper asked for it over and
        over, one face at a time.)"""
        if self._stop is not None:
            self.banned[self._stop] = True
            self._stop = None

    def _open(self) -> np.ndarray:
        return ~(self.tried | self.world.imaged[self.faces])

    def open_faces(self) -> np.ndarray:
        """Face indices (into the coverage map) still to image: not imaged, not yet tried."""
        return self.faces[self._open()]

    def hand_over(self) -> np.ndarray:
        """Give up the rest of the plan: its open faces (as `open_faces`), all now tried here."""
        out = self.open_faces()
        self.tried[:] = True
        return out

    def next_stop(self) -> tuple[int, np.ndarray] | None:
        """(passage, resting point) of the next panorama, or None when nothing is left open."""
        while True:
            idx = np.flatnonzero(self._open())
            if idx.size == 0:
                return None
            f = idx[0]
            near = np.asarray(self.rest_tree.query_ball_point(self.centroids[f], self.range_m))
            near = near[~self.banned[near]] if near.size else near
            covers = near[rig_sees(self.world.rig, self.range_m, self.rest[near],
                                   self.rest_tangent[near],
                                   np.repeat(self.centroids[f][None], near.size, axis=0))] \
                if near.size else near
            if covers.size == 0:
                self.tried[f] = True  # no resting place sees it: skip, never retry
                continue
            open_ = self._open()
            seen = self._seen(self.rest[covers], self.rest_tangent[covers])
            gain = np.array([self.area[h][open_[h]].sum() for h in seen])
            best = covers[int(np.argmax(gain))]
            self._frontier = f
            self._stop = int(best)
            return int(self.passage[f]), self.rest[best]


class PaperStops:
    """The paper's imaging plan: one panorama on the centreline every 2R (R the camera range at
    the target resolution), at the middle of each 2R of passage, in sweep order (eq. 8's
    d / (2R) stops). It maps only part of the wall where the camera range does not span the
    section; the mission's coverage tells how much."""

    def __init__(self, world, stops: list | None = None):
        self._next = 0
        if stops is not None:
            self.stops = stops
            return
        cave, r = world.cave, world.robot.radius_m
        spacing = 2.0 * float(world.coverage.range_m)
        stops = []
        for k, p in enumerate(cave.passages):
            start = 0.0 if p.parent is not None else max(float(p.station_m[0]), 0.0)
            s = np.arange(start + 0.5 * spacing, float(p.station_m[-1]) + 1e-9, spacing)
            key = s if p.parent is None else np.full(s.size, p.junction_station_m)
            for si, ki in zip(s, key, strict=True):
                stops.append((float(ki), k, float(si)))
        stops.sort()
        self.stops = [(k, resting_point(cave, k, s, 0.0, r)) for _, k, s in stops]
        self.stops = [(k, pt) for k, pt in self.stops if np.isfinite(pt[2])]

    def mark_done(self, position: np.ndarray) -> None:
        """Nothing to learn: the plan is fixed."""

    def give_up_stop(self) -> None:
        """Nothing to learn: the next stop is the next of the plan anyway."""

    def next_stop(self) -> tuple[int, np.ndarray] | None:
        if self._next >= len(self.stops):
            return None
        self._next += 1
        return self.stops[self._next - 1]
