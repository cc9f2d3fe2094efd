"""The 3D viewer: one self-contained HTML page (no server, no CDN) of a mission or of a cave.

A mission page shows the cave mesh coloured by what was mapped (imaged / delivered, the
delivered resolution, or when it was delivered), the skylight and both bases, every robot's
hop arcs, the radio links and the routes to Base 0, failed robots and rock falls, at any time
of the mission (slider, play / pause), with the mission clock and the delivered fraction.
A cave page shows a generated cave with its passages and their centrelines coloured by
clearance.

The page is `viewer.html` with three.js (vendored at a pinned version in `vendor/`, see its
README) and `viewer.js` inlined, and the data as gzip-compressed typed arrays in base64
(`DecompressionStream` unpacks them in the browser). Why three.js rather than plotly's
offline bundle: measured in `benchmarks/bench_viewer.py` (docs/viewer.md has the figures).

What moves comes from the event log (`MissionReplay`); when each face was imaged and delivered
comes from `FaceTimes`; both live in `caveswarm.sim.replay` and are reused here. Radio links and
routes at each shown time are recomputed by a World of the same scenario that is never
stepped: its link model, its rock-fall cuts and its routing, fed the replayed positions.
"""

from __future__ import annotations

import base64
import gzip
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from caveswarm import __version__
from caveswarm.atomic import atomic_write
from caveswarm.errors import ConfigError

if TYPE_CHECKING:
    from caveswarm.cave import Cave
    from caveswarm.sim.events import EventLog
    from caveswarm.sim.replay import FaceTimes, MissionReplay
    from caveswarm.sim.world import World

PAGE_FILE = "mission.html"
FACE_FILE = "faces.npz"
_HERE = Path(__file__).resolve().parent
# Shown times of a mission: evenly spaced, the last one at the end of the mission.
DEFAULT_FRAMES = 240
# Above this many faces the display mesh is decimated (the coverage data stay per face of the
# full mesh; each drawn face is one of the full mesh's). The paper cave has about 196 k faces a
# km: 1 km is drawn whole, 5 km (964 k faces) decimated (docs/viewer.md has the figures).
DISPLAY_FACE_LIMIT = 500_000

# Colours (sRGB). The wall classes are the 2D figures' (mission_draw.COVER_COLOURS).
COLOURS = {
    "background": "#20232a",
    "other": "#7d7266",  # faces that are not target walls (floor, unreachable)
    "centreline": "#ffffff",
    "link": "#56b4e9",
    "route": "#f0e442",
    "failed": "#ff3b30",
    "radio_lost": "#ffb000",
    "rockfall": "#ff8a5c",
    # viridis at 9 evenly spaced points (matplotlib), for every continuous scale
    "ramp": [
        "#440154",
        "#472d7b",
        "#3b528b",
        "#2c728e",
        "#21918c",
        "#28ae80",
        "#5ec962",
        "#addc30",
        "#fde725",
    ],
    "passages": ["#8c7f6e", "#5d8aa8", "#a8745d", "#7a9a5d", "#9a5d8c", "#5d9a94"],
}
# Robot colours: matplotlib's tab20, repeated for larger teams.
ROBOT_COLOURS = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94",
    "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5",
]  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Per-face record of a mission (written by `simulate --out`, read by `view`)
# ---------------------------------------------------------------------------------------------
@dataclass
class FaceRecord:
    """Per face of the cave mesh (F,): first time imaged and delivered at the target
    resolution (s, inf never, from `FaceTimes`), the best resolution delivered by the end
    (mm^2/px, inf none), whether the face is a target wall, and its area (m^2)."""

    imaged_t_s: np.ndarray
    delivered_t_s: np.ndarray
    delivered_res_mm2_per_px: np.ndarray
    target: np.ndarray
    area_m2: np.ndarray
    res_target_mm2_per_px: float
    exact_times: bool

    @classmethod
    def from_world(cls, world: World, times: FaceTimes) -> FaceRecord:
        return cls(
            times.imaged_t_s.copy(),
            times.delivered_t_s.copy(),
            np.asarray(world.delivered_res, float).copy(),
            np.asarray(world.target_mask, bool).copy(),
            np.asarray(world.coverage.area_m2, float).copy(),
            float(world.res_target),
            bool(times.exact),
        )

    def save(self, path: str | os.PathLike) -> Path:
        """Compressed .npz, written to a temporary name and renamed."""
        arrays = {
            "imaged_t_s": self.imaged_t_s,
            "delivered_t_s": self.delivered_t_s,
            "delivered_res_mm2_per_px": self.delivered_res_mm2_per_px,
            "target": self.target,
            "area_m2": self.area_m2,
            "res_target_mm2_per_px": self.res_target_mm2_per_px,
            "exact_times": self.exact_times,
        }
        return atomic_write(path, lambda tmp: np.savez_compressed(tmp, **arrays), None)

    def check(self, n_faces: int, run_dir: str | os.PathLike) -> None:
        """Refuse a record made for another mesh than the cave's (`n_faces` faces)."""
        if self.target.size != n_faces:
            raise ConfigError(
                "run folder",
                str(run_dir),
                f"{FACE_FILE} has {self.target.size} faces but the scenario's cave has "
                f"{n_faces} (made by another version of the cave generator?)",
            )

    @classmethod
    def load(cls, path: str | os.PathLike) -> FaceRecord:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(
                "run folder",
                str(path.parent),
                f"has no {path.name} (written by `caveswarm simulate --out` since the viewer "
                "came; simulate the mission again)",
            )
        with np.load(path) as z:
            rec = cls(
                z["imaged_t_s"],
                z["delivered_t_s"],
                z["delivered_res_mm2_per_px"],
                z["target"].astype(bool),
                z["area_m2"],
                float(z["res_target_mm2_per_px"]),
                bool(z["exact_times"]),
            )
        return rec


# ---------------------------------------------------------------------------------------------
# Scenes: typed arrays plus the JSON that describes them
# ---------------------------------------------------------------------------------------------
class _Arrays:
    """Named little-endian arrays packed one after another (4-byte aligned)."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.meta: dict[str, dict[str, Any]] = {}
        self.size = 0

    def add(self, name: str, values: np.ndarray, dtype: str) -> None:
        a = np.ascontiguousarray(np.asarray(values).ravel(), np.dtype(dtype).newbyteorder("<"))
        self.meta[name] = {"dtype": dtype, "offset": self.size, "length": int(a.size)}
        raw = a.tobytes()
        pad = (-len(raw)) % 4
        self.parts.append(raw + b"\0" * pad)
        self.size += len(raw) + pad

    def blob(self) -> bytes:
        return b"".join(self.parts)


@dataclass
class DisplayMesh:
    """The mesh the page draws and, per display face, the full-mesh face it shows."""

    vertices: np.ndarray
    faces: np.ndarray
    source_face: np.ndarray
    full_faces: int

    @property
    def decimated(self) -> bool:
        return self.faces.shape[0] < self.full_faces


def display_mesh(cave: Cave, max_faces: int = DISPLAY_FACE_LIMIT) -> DisplayMesh:
    """The cave mesh as drawn: whole up to `max_faces`; above it, decimated by vertex
    clustering (Rossignac and Borrel 1993: vertices snapped to a grid of cells and merged,
    faces that collapse dropped), the cell grown until at most `max_faces` remain. Each kept
    face is one of the full mesh's, so it shows that face's coverage state exactly."""
    v = np.asarray(cave.mesh.vertices, np.float64)
    f = np.asarray(cave.mesh.faces, np.int64)
    n = len(f)
    if n <= max_faces:
        return DisplayMesh(v, f, np.arange(n), n)
    # About two faces per cell the surface crosses: cells of sqrt(2 area / faces) to start.
    cell = math.sqrt(2.0 * float(cave.mesh.area) / max_faces)
    lo = v.min(axis=0)
    for _ in range(12):
        grid = np.floor((v - lo) / cell).astype(np.int64)
        key = np.ravel_multi_index(grid.T, grid.max(axis=0) + 1)
        _, cluster = np.unique(key, return_inverse=True)
        cf = cluster[f]
        live = (cf[:, 0] != cf[:, 1]) & (cf[:, 1] != cf[:, 2]) & (cf[:, 0] != cf[:, 2])
        # Two faces on the same three clusters are one face now (keep the first).
        _, first = np.unique(np.sort(cf[live], axis=1), axis=0, return_index=True)
        src = np.flatnonzero(live)[np.sort(first)]
        if len(src) <= max_faces:
            break
        cell *= 1.05 * math.sqrt(len(src) / max_faces)
    k = cluster.max() + 1
    count = np.bincount(cluster, minlength=k)[:, None]
    centre = np.stack([np.bincount(cluster, v[:, j], minlength=k) for j in range(3)], axis=1)
    return DisplayMesh(centre / count, cf[src], src, n)


def _passage_names(cave: Cave) -> list[str]:
    return ["main passage" if p.parent is None else f"branch {k}"
            for k, p in enumerate(cave.passages)]  # fmt: skip


def _centrelines(cave: Cave, arrays: _Arrays, step_m: float) -> tuple[list[dict], dict]:
    """Each passage's centreline resampled every `step_m` (m), with its clearance (m): the
    distance from the centreline to the nearest wall (`Cave.clearance`)."""
    out, lo, hi = [], math.inf, -math.inf
    for k, (p, name) in enumerate(zip(cave.passages, _passage_names(cave), strict=True)):
        s = np.arange(p.station_m[0], p.station_m[-1] + 0.5 * step_m, step_m)
        xyz = np.stack([np.interp(s, p.station_m, p.points[:, j]) for j in range(3)], axis=1)
        clear = cave.clearance(xyz)
        arrays.add(f"centre_{k}", xyz, "f4")
        arrays.add(f"clear_{k}", clear, "f4")
        lo, hi = min(lo, float(clear.min())), max(hi, float(clear.max()))
        out.append({"index": k, "name": f"{name} ({p.length_m:,.0f} m)",
                    "min_clearance_m": float(clear.min())})  # fmt: skip
    return out, {"lo": lo, "hi": hi}


def _views(cave: Cave) -> list[dict[str, Any]]:
    """Initial cameras: the skylight from above and beside, along the passage from the foot of
    the shaft, and the whole cave."""
    b0, b1 = np.asarray(cave.base0, float), np.asarray(cave.base1, float)
    p = cave.passages[0]
    spec = cave.spec
    depth = max(float(b0[2] - b1[2]), 1.0)
    tangent = np.asarray(p.tangent[0], float)
    side = np.array([-tangent[1], tangent[0], 0.0])
    lo, hi = cave.mesh.bounds
    centre = 0.5 * (lo + hi)
    span = float(np.linalg.norm(hi - lo))
    ahead = float(min(p.length_m, 60.0))
    eye_z = float(np.interp(2.0, p.station_m, p.points[:, 2]))
    look_at = np.array([np.interp(ahead, p.station_m, p.points[:, j]) for j in range(3)])
    start = np.array([np.interp(-0.5 * spec.skylight_radius_m, p.station_m, p.points[:, j])
                      for j in range(2)] + [eye_z])  # fmt: skip
    sky_d = 1.6 * depth + 4.0 * spec.skylight_radius_m
    return [
        {
            "key": "skylight",
            "name": "skylight",
            "help": "the entrance shaft, Base 0 on its rim and Base 1 at its foot",
            "from": (
                b1 + 0.35 * sky_d * side - 0.45 * sky_d * tangent + np.array([0, 0, 0.9 * sky_d])
            ).tolist(),  # fmt: skip
            "to": (0.5 * (b0 + b1) + 0.15 * depth * tangent).tolist(),
        },
        {
            "key": "passage",
            "name": "along the passage",
            "help": "from the foot of the shaft, looking down the main passage",
            "from": start.tolist(),
            "to": look_at.tolist(),
        },
        {
            "key": "overview",
            "name": "whole cave",
            "help": "the whole cave from above and to one side",
            "from": (centre + span * np.array([-0.1, -0.85, 0.5])).tolist(),
            "to": centre.tolist(),
        },
    ]


def _common_meta(cave: Cave, arrays: _Arrays, dm: DisplayMesh) -> dict[str, Any]:
    arrays.add("vertices", dm.vertices, "f4")
    arrays.add("faces", dm.faces, "u4")
    step = max(cave.spec.station_step_m, sum(p.length_m for p in cave.passages) / 4000.0)
    passages, clear_scale = _centrelines(cave, arrays, step)
    depth = float(cave.base0[2] - cave.base1[2])
    return {
        "colours": COLOURS,
        "views": _views(cave),
        "passages": passages,
        "clear_scale": clear_scale,
        "bases": [
            {
                "name": f"Base 0 (rim, {depth:.0f} m up)",
                "xyz": list(map(float, cave.base0)),
                "shape": "diamond",
                "colour": "#f0e442",
            },
            {
                "name": "Base 1 (foot of the skylight)",
                "xyz": list(map(float, cave.base1)),
                "shape": "tri",
                "colour": "#d55e00",
            },
        ],  # fmt: skip
        "skylight": {
            "name": f"skylight ({2 * cave.spec.skylight_radius_m:.0f} m wide)",
            "xyz": [
                float(cave.base0[0]),
                float(cave.base0[1]) + cave.spec.skylight_radius_m,
                float(cave.base0[2]),
            ],
        },  # fmt: skip
        "display": {"faces": int(dm.faces.shape[0]), "full_faces": dm.full_faces},
    }


def cave_page(cave: Cave, path: str | os.PathLike, title: str | None = None,
              max_faces: int = DISPLAY_FACE_LIMIT) -> Path:  # fmt: skip
    """A page of the cave alone: mesh (rock, or by passage), centrelines by clearance."""
    arrays = _Arrays()
    dm = display_mesh(cave, max_faces)
    meta = _common_meta(cave, arrays, dm)
    _, _, pid = cave.locate(cave.mesh.triangles_center[dm.source_face])
    arrays.add("face_passage", pid, "u1" if len(cave.passages) < 256 else "u2")
    total = sum(p.length_m for p in cave.passages)
    s = cave.summary()
    meta.update(
        kind="cave",
        title=title or f"cave: {cave.spec.body}, {total:,.0f} m of passages (seed {cave.seed})",
        subtitle=(
            f"{len(cave.passages)} passages, {s['faces']:,} faces"
            f"{_decimation_note(dm)}; minimum centreline clearance {s['min_clearance_m']:.2f} m"
        ),
        modes=[{"key": "passage", "name": "by passage"}, {"key": "rock", "name": "plain rock"}],
    )
    return write_page(meta, arrays, path)


def _decimation_note(dm: DisplayMesh) -> str:
    if not dm.decimated:
        return ""
    return f" (drawn with {dm.faces.shape[0]:,}, decimated for display)"


RADIO_LOST = 3  # a status code of the page only (the World's are stowed, active, failed)


def _frame_links(world: World, replay: MissionReplay, frame_t: np.ndarray, rocks: list[dict]):
    """Per shown time: robot positions (K, N, 3), status codes (K, N: the World's, and
    RADIO_LOST), link pairs and the
    next hop of every node on its route to Base 0 ((K, N + 2), -1 none).

    `world` is used as a calculator and must be a World that no mission is using: its robot
    state is overwritten with the replayed one before each `World.links()`.
    """
    from caveswarm.sim.world import ACTIVE, FAILED, STOWED

    code = {"stowed": STOWED, "active": ACTIVE, "failed": FAILED}
    k_n = (len(frame_t), replay.n_robots)
    pos = np.empty((*k_n, 3))
    status = np.empty(k_n, np.uint8)
    pairs, offsets = [], [0]
    nxt = np.full((k_n[0], k_n[1] + 2), -1, np.int64)
    for k, t in enumerate(frame_t):
        pos[k] = replay.positions_at(float(t))
        status[k] = [code[s] for s in replay.status_at(float(t))]
        # 3: in the cave with its radio lost (it still moves and images, but relays nothing)
        status[k][(status[k] == ACTIVE) & (replay.radio_fail_s <= t)] = RADIO_LOST
        world.pos = pos[k].copy()
        world.status = np.where(status[k] == RADIO_LOST, ACTIVE, status[k]).astype(np.int64)
        world.radio_ok = replay.radio_fail_s > t
        world._rock_closed = [(r["passage"], r["station_m"]) for r in rocks if r["t_s"] <= t]
        world._links_dirty = True
        links, routes = world.links()
        pairs.append(np.asarray(links.pairs, np.int64).reshape(-1, 2))
        offsets.append(offsets[-1] + len(pairs[-1]))
        nxt[k] = routes.next_hop
    return pos, status, np.concatenate(pairs) if pairs else np.zeros((0, 2)), offsets, nxt


def mission_page(
    world: World,
    log: EventLog,
    faces: FaceRecord,
    path: str | os.PathLike,
    t_end_s: float,
    outcome: str = "",
    frames: int = DEFAULT_FRAMES,
    max_faces: int = DISPLAY_FACE_LIMIT,
    title: str | None = None,
) -> Path:
    """The page of a mission from its log and per-face record.

    `world`: a World of the mission's scenario that is not being stepped (a fresh
    `World(scenario)`, or `World(scenario, cave=...)` to share a cave already built); its cave,
    team and radio model are used, and its state is overwritten.
    """
    from caveswarm.sim.replay import MissionReplay, coverage_curve

    cave = world.cave
    faces.check(len(cave.mesh.faces), "the mission")
    replay = MissionReplay.from_log(log, cave, n_robots=world.n, t_end_s=t_end_s,
                                    travel_hop_m=world.options.travel_hop_m,
                                    radius_m=world.robot.radius_m)  # fmt: skip
    arrays = _Arrays()
    dm = display_mesh(cave, max_faces)
    meta = _common_meta(cave, arrays, dm)
    src = dm.source_face
    arrays.add("imaged_t", faces.imaged_t_s[src], "f4")
    arrays.add("delivered_t", faces.delivered_t_s[src], "f4")
    arrays.add("res", faces.delivered_res_mm2_per_px[src], "f4")
    arrays.add("target", faces.target[src], "u1")

    rocks = []
    for e in log.events:
        if e.action == "rockfall" and e.outcome == "closed":
            p = cave.passages[int(e.detail["passage"])]
            s = float(e.detail["station_m"])
            xyz = [float(np.interp(s, p.station_m, p.points[:, j])) for j in range(3)]
            rocks.append({"t_s": e.t_s, "passage": int(e.detail["passage"]), "station_m": s,
                          "xyz": xyz})  # fmt: skip
    frame_t = np.linspace(0.0, t_end_s, max(int(frames), 2))
    pos, status, pairs, offsets, nxt = _frame_links(world, replay, frame_t, rocks)
    arrays.add("frame_t", frame_t, "f4")
    arrays.add("robot_pos", pos, "f4")
    arrays.add("robot_status", status, "u1")
    arrays.add("link_offsets", offsets, "u4")
    arrays.add("link_pairs", pairs, "u2")
    arrays.add("route_next", nxt, "i2")

    track_xyz, track_t, track_off = [], [], [0]
    for i in range(replay.n_robots):
        moves = sorted((m for m in replay.moves if m.robot == i), key=lambda m: m.t0_s)
        pts = [m.path for m in moves]
        ts = [m.times for m in moves]
        xyz = np.vstack(pts) if pts else np.zeros((0, 3))
        track_xyz.append(xyz)
        track_t.append(np.concatenate(ts) if ts else np.zeros(0))
        track_off.append(track_off[-1] + len(xyz))
    arrays.add("track_offsets", track_off, "u4")
    arrays.add("track_xyz", np.vstack(track_xyz), "f4")
    arrays.add("track_t", np.concatenate(track_t), "f4")

    ct, ci, cd = coverage_curve(_times(faces), faces.area_m2, faces.target)
    arrays.add("curve_t", ct, "f4")
    arrays.add("curve_imaged", ci, "f4")
    arrays.add("curve_delivered", cd, "f4")

    done = faces.delivered_res_mm2_per_px[faces.target & np.isfinite(faces.delivered_t_s)]
    res_lo = float(done.min()) if done.size else faces.res_target_mm2_per_px / 10.0
    res_hi = faces.res_target_mm2_per_px
    res_lo = min(res_lo, 0.999 * res_hi)
    sc = world.scenario
    n_fail = int(np.isfinite(replay.fail_s).sum())
    meta.update(
        kind="mission",
        title=title or f"{sc.name}: seed {sc.seed}, policy {sc.mission.policy}",
        subtitle=(
            f"{outcome or replay.outcome or 'log'} at {_hms(t_end_s)}; {world.n} mobile robots, "
            f"{n_fail} failed, {len(rocks)} rock falls; target {res_hi:g} mm²/px"
            f"{'' if faces.exact_times else ' (approximate delivery times)'}"
            f"{_decimation_note(dm)}"
        ),
        t_end_s=float(t_end_s),
        n_robots=int(world.n),
        robot_colours=[ROBOT_COLOURS[i % len(ROBOT_COLOURS)] for i in range(world.n)],
        rockfalls=rocks,
        max_links=int(max(max(np.diff(offsets), default=0), world.n + 2)),
        fps=12,
        res_scale={"lo": res_lo, "hi": res_hi},
        modes=[
            {"key": "cover", "name": "imaged / delivered"},
            {
                "key": "res",
                "name": "mapped resolution",
                "lo": f"{res_lo:.2g}",
                "hi": f"{res_hi:g}",
                "unit": "mm²/px delivered (best by the end)",
            },
            {
                "key": "time",
                "name": "delivery time",
                "lo": "0:00:00",
                "hi": _hms(t_end_s),
                "unit": "delivered to Base 0 at",
            },
        ],  # fmt: skip
        colours={
            **COLOURS,
            "delivered": "#009e73",
            "imaged": "#e69f00",
            "not_imaged": "#d0d0d0",
        },
    )
    return write_page(meta, arrays, path)


def _times(faces: FaceRecord) -> FaceTimes:
    from caveswarm.sim.replay import FaceTimes

    return FaceTimes(faces.imaged_t_s, faces.delivered_t_s, faces.exact_times)


def _hms(t_s: float) -> str:
    t = int(round(t_s))
    return f"{t // 3600:d}:{t // 60 % 60:02d}:{t % 60:02d}"


# ---------------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------------
def _script_safe(text: str) -> str:
    """Text that cannot end its <script> element early."""
    return text.replace("</", "<\\/")


def write_page(meta: dict[str, Any], arrays: _Arrays, path: str | os.PathLike) -> Path:
    """Fill viewer.html with the data, three.js and the viewer script; write atomically."""
    path = Path(path)
    meta = {**meta, "arrays": arrays.meta, "caveswarm_version": __version__}
    parts = {
        "VERSION": __version__,
        "TITLE": _html_escape(meta.get("title", "caveswarm")),
        "META": _script_safe(json.dumps(meta, allow_nan=False, separators=(",", ":"))),
        "DATA": base64.b64encode(gzip.compress(arrays.blob(), 6, mtime=0)).decode("ascii"),
        "THREE": (_HERE / "vendor" / "three.min.js").read_text(),
        "VIEWER": _script_safe((_HERE / "viewer.js").read_text()),
    }
    template = (_HERE / "viewer.html").read_text()
    html = re.sub(r"__([A-Z]+)__", lambda m: parts.get(m.group(1), m.group(0)), template)
    return atomic_write(path, lambda tmp: tmp.write_text(html, encoding="utf-8"), "output")


def _html_escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
