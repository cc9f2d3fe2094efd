"""Table 4 of the paper from its equations: robots (eq. 7), camera range (eq. 6), map time.

Map-time models, each a named reading of the paper (docs/paper.md compares them cell by cell):

- ``paper_fit``: T = 1.10 (d/30 + 2) + 1.003 (d + 30) / (2R) minutes. A two-constant FIT of the
  paper's Table 4 (shared/paper/FACTS.md), not a physical model: about 1.1 min per robot placed
  plus one turret turn (about 1 min) per imaging stop over the cave length plus 30 m. Within
  1.2 min of all 24 cells of the table.
- ``eq9_literal``: eqs. 8 and 9 exactly as printed, T_h = d/30 + d/(2R) hops and
  T = (d/30) t_h1 + (d/(2R)) (t_h2 + 1) + T_h, in minutes, with the flight times t_h1 (30 m hop)
  and t_h2 (2R hop) from the ballistic hop physics
  (`caveswarm.physics.ballistics.ballistic_min_dv`) in the 3 m x 4 m tube. As printed it adds
  a hop count to a time; we keep that (1 min per hop).
- ``simulated``: a slot filled by the world simulation (`register_model`), which runs the mission.

Everything is vectorised over (resolution, length) grids.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from caveswarm.errors import ConfigError
from caveswarm.mapping.camera import CameraModel
from caveswarm.physics.body import GRAVITY_MPS2

FloatArray = NDArray[np.float64]

MARS_G_M_S2 = GRAVITY_MPS2["mars"]  # 3.711 m/s^2, the paper's

# --- the paper's Table 4 (map time in minutes; cave 3 m high, 4 m wide) ------------------------
PAPER_LENGTHS_M = np.array([250.0, 500.0, 1000.0, 2000.0])
PAPER_RES_MM2_PER_PX = np.array([5.0, 10.0, 20.0, 30.0, 50.0, 80.0])
PAPER_RANGE_M = np.array([1.96, 2.77, 3.92, 4.80, 6.20, 7.84])
PAPER_ROBOTS = np.array([11, 19, 36, 69])
PAPER_MAP_TIME_MIN = np.array(
    [
        [83, 156, 303, 595],
        [62, 116, 225, 443],
        [47, 88, 171, 335],
        [41, 76, 147, 288],
        [34, 63, 123, 241],
        [29, 54, 105, 205],
    ],
    dtype=np.float64,
)
PAPER_FIT_TOLERANCE_MIN = 1.2
"""The fit is accepted when it is within this many minutes of every one of the 24 cells."""


@dataclass(frozen=True)
class MissionSetup:
    """What the Table 4 models assume about the mission (defaults: the paper's Table 4).

    link_range_m: robot-to-robot radio range (30 m, eq. 7); tube_height_m, tube_width_m: the
    cave section (3 m x 4 m); g_m_s2: gravity (Mars); robot_radius_m: SphereX is a 0.30 m
    sphere; ceiling_clearance_m: margin kept under the ceiling at the apex of a hop;
    turret_turn_min: one panorama (1 rpm turret), the "+1" of eq. 9.
    """

    link_range_m: float = 30.0
    tube_height_m: float = 3.0
    tube_width_m: float = 4.0
    g_m_s2: float = MARS_G_M_S2
    robot_radius_m: float = 0.15
    ceiling_clearance_m: float = 0.10
    turret_turn_min: float = 1.0
    camera: CameraModel = field(default_factory=CameraModel)

    def __post_init__(self) -> None:
        positive = ("link_range_m", "tube_height_m", "tube_width_m", "g_m_s2", "robot_radius_m")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"setup.{name}", getattr(self, name), "must be > 0")
        if not self.max_apex_m > 0.0:
            raise ConfigError(
                "setup.tube_height_m",
                self.tube_height_m,
                "must exceed the robot diameter plus the ceiling clearance",
            )

    @property
    def max_apex_m(self) -> float:
        """Highest rise of the robot centre above its launch point in the tube, m.

        The centre starts one radius above the floor and must stay one radius plus the clearance
        under the ceiling: H - 2 r - clearance (2.6 m in the paper's tube).
        """
        return self.tube_height_m - 2.0 * self.robot_radius_m - self.ceiling_clearance_m


PAPER_SETUP = MissionSetup()


def robots_needed(length_m: ArrayLike, link_range_m: float = 30.0) -> NDArray[np.int64]:
    """Robots needed to span a cave (paper eq. 7, rounded up): N = ceil(d / 30) + 2.

    A relay every `link_range_m` metres from Base 1 at the foot of the entrance, plus Base 0 and
    Base 1 (11, 19, 36, 69 for 0.25, 0.5, 1, 2 km). A length that is an exact multiple of the
    range needs no extra robot; the 1e-9 guards against d / 30 landing just above an integer.
    """
    d = _check_positive("lengths_m", length_m)
    return (np.ceil(d / link_range_m - 1e-9) + 2).astype(np.int64)


def hops_eq8(length_m: ArrayLike, range_m: ArrayLike, link_range_m: float = 30.0) -> FloatArray:
    """Number of hops to map the cave (paper eq. 8): T_h = d / 30 + d / (2R), dimensionless.

    d/30 hops to place the relays, d/(2R) imaging stops 2R apart. Not rounded (as printed).
    """
    d = np.asarray(length_m, dtype=np.float64)
    r = np.asarray(range_m, dtype=np.float64)
    return d / link_range_m + d / (2.0 * r)


def hop_flight_time_s(range_m: ArrayLike, setup: MissionSetup = PAPER_SETUP) -> FloatArray:
    """Flight time (s) of a level ballistic hop of `range_m` metres in the setup's tube.

    Calls the hop physics, `caveswarm.physics.ballistics.ballistic_min_dv`, for a hop that starts
    and ends at the same height (dz = 0) with its apex capped by the tube (`setup.max_apex_m`): the
    minimum-delta-v hop that fits under the ceiling.
    """
    from caveswarm.physics.ballistics import ballistic_min_dv  # the hop physics owns ballistics

    rng = np.asarray(range_m, dtype=np.float64)
    out = ballistic_min_dv(rng, np.zeros_like(rng), setup.max_apex_m, setup.g_m_s2)
    return np.asarray(out["t_flight_s"], dtype=np.float64).reshape(rng.shape)


# --- models --------------------------------------------------------------------------------
ModelFn = Callable[[FloatArray, FloatArray, MissionSetup], FloatArray]
"""(length_m (..), res_mm2_per_px (..), setup) -> map time in minutes (..), broadcasting."""


@dataclass(frozen=True)
class MapTimeModel:
    """A named map-time model: what it computes, what it assumes, and whether it is a fit."""

    name: str
    label: str
    description: str
    assumptions: tuple[str, ...]
    fn: ModelFn | None
    is_fit: bool = False

    @property
    def available(self) -> bool:
        """False for a slot (``simulated``) that has not been filled yet."""
        return self.fn is not None

    def map_time_min(
        self, length_m: ArrayLike, res_mm2_per_px: ArrayLike, setup: MissionSetup = PAPER_SETUP
    ) -> FloatArray:
        """Map time in minutes, broadcast over lengths (m) and resolutions (mm^2/px)."""
        d = _check_positive("lengths_m", length_m)
        r = _check_positive("resolutions", res_mm2_per_px)
        if self.fn is None:
            return np.full(np.broadcast_shapes(d.shape, r.shape), np.nan)
        return np.asarray(self.fn(d, r, setup), dtype=np.float64)


PAPER_FIT_A_MIN = 1.10
PAPER_FIT_B_MIN = 1.003


def paper_fit_min(length_m: FloatArray, res: FloatArray, setup: MissionSetup) -> FloatArray:
    """FIT of the paper's Table 4 (FACTS.md), minutes: T = 1.10 (d/30 + 2) + 1.003 (d+30)/(2R).

    d and R in metres, R = camera range at `res` (eq. 6 inverse). d/30 + 2 is eq. 7 unrounded.
    """
    rng = setup.camera.range_m(res)
    return PAPER_FIT_A_MIN * (length_m / setup.link_range_m + 2.0) + PAPER_FIT_B_MIN * (
        length_m + setup.link_range_m
    ) / (2.0 * rng)


def eq9_literal_min(length_m: FloatArray, res: FloatArray, setup: MissionSetup) -> FloatArray:
    """Paper eq. 9 as printed, minutes: (d/30) t_h1 + (d/(2R)) (t_h2 + 1) + T_h.

    t_h1, t_h2: flight times (converted to minutes) of a 30 m hop and of a 2R hop from the hop
    physics; "+1": one turret turn (min) per imaging stop; T_h: eq. 8 hop count, added as
    minutes exactly as the equation is printed.
    """
    rng = setup.camera.range_m(res)
    t_h1_min = hop_flight_time_s(np.asarray(setup.link_range_m), setup) / 60.0
    # One physics call per distinct resolution, not per cell: the hop time depends on R only.
    r_flat, inverse = np.unique(np.ravel(rng), return_inverse=True)
    t_h2_min = (hop_flight_time_s(2.0 * r_flat, setup) / 60.0)[inverse].reshape(np.shape(rng))
    stops = length_m / (2.0 * rng)
    relay_hops = length_m / setup.link_range_m
    return (
        relay_hops * t_h1_min
        + stops * (t_h2_min + setup.turret_turn_min)
        + hops_eq8(length_m, rng, setup.link_range_m)
    )


MODELS: dict[str, MapTimeModel] = {}


def register_model(model: MapTimeModel) -> None:
    """Add or replace a map-time model (the world simulation fills ``simulated`` this way)."""
    MODELS[model.name] = model


register_model(
    MapTimeModel(
        name="paper_fit",
        label="fit",
        description="FIT of the paper's Table 4: T = 1.10 (d/30 + 2) + 1.003 (d + 30)/(2R) min",
        assumptions=(
            "a fit of the table's 24 cells, not derived from eq. 9",
            "about 1.1 min per robot placed (d/30 + 2, unrounded)",
            "about 1 min (one 1 rpm turret turn) per imaging stop, stops 2R apart over d + 30 m",
        ),
        fn=paper_fit_min,
        is_fit=True,
    )
)
register_model(
    MapTimeModel(
        name="eq9_literal",
        label="eq9",
        description="eq. 8 and 9 as printed, ballistic hop times on Mars in the 3 m tube",
        assumptions=(
            "t_h1, t_h2: flight times of level minimum-delta-v ballistic hops of 30 m and 2R, "
            "apex capped at tube height - robot diameter - 0.1 m (2.6 m), Mars g = 3.711 m/s^2",
            "hops start and end at the same height (flat floor), no slew or settling time",
            "all times in minutes; the +1 is one turret turn (60 s) per imaging stop",
            "T_h, a hop COUNT, is added to the time as 1 min per hop, as printed",
            "hops and stops are not rounded to whole numbers, as printed",
        ),
        fn=eq9_literal_min,
    )
)
SIMULATED_MODELS = ("simulated_paper_ops", "simulated", "full_map")
"""Slots filled by running missions (`caveswarm.missions.table4`, `table4 --simulate`)."""
for _name in SIMULATED_MODELS:
    register_model(
        MapTimeModel(
            name=_name,
            label="sim",
            description="the world simulation runs the mission (table4 --simulate)",
            assumptions=("filled by the world simulation (caveswarm.missions.table4)",),
            fn=None,
        )
    )

DEFAULT_MODELS = ("paper_fit", "eq9_literal")


def get_models(names: Sequence[str]) -> list[MapTimeModel]:
    """Models by name; ConfigError naming the unknown one and the choices."""
    out = []
    for name in names:
        if name not in MODELS:
            raise ConfigError("model", name, f"must be one of {', '.join(sorted(MODELS))}")
        out.append(MODELS[name])
    return out


# --- the table -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Table4:
    """Table 4 over a grid: rows are resolutions, columns cave lengths.

    Paper values are NaN outside the paper's 24 cells. `map_time_min[name]` is (R, L) minutes.
    """

    lengths_m: FloatArray
    res_mm2_per_px: FloatArray
    range_m: FloatArray
    robots: NDArray[np.int64]
    map_time_min: dict[str, FloatArray]
    models: list[MapTimeModel]
    paper_range_m: FloatArray
    paper_robots: FloatArray
    paper_map_time_min: FloatArray
    setup: MissionSetup

    def diff_min(self, name: str) -> FloatArray:
        """Model minus paper, minutes (NaN where the paper has no cell)."""
        return self.map_time_min[name] - self.paper_map_time_min

    def max_abs_diff_min(self, name: str) -> float:
        """Largest |model - paper| over the paper cells in this table, minutes (NaN if none)."""
        diff = np.abs(self.diff_min(name))
        return float(np.nanmax(diff)) if np.any(np.isfinite(diff)) else math.nan

    @property
    def n_paper_cells(self) -> int:
        """How many of the paper's 24 cells this table contains."""
        return int(np.isfinite(self.paper_map_time_min).sum())

    def fit_within_tolerance(self, name: str = "paper_fit") -> bool:
        """True when `name` is within PAPER_FIT_TOLERANCE_MIN of every paper cell present."""
        diff = np.abs(self.diff_min(name))
        finite = np.isfinite(self.paper_map_time_min)
        return bool(np.all(diff[finite] <= PAPER_FIT_TOLERANCE_MIN)) and bool(finite.any())


def _check_positive(name: str, values: ArrayLike) -> FloatArray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.size == 0 or np.any(~np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ConfigError(name, values if arr.size < 20 else f"{arr.size} values", "must be > 0")
    return arr


def _paper_lookup(values: FloatArray, paper: FloatArray) -> NDArray[np.int64]:
    """Index of each value in the paper's axis, -1 where it is not one of the paper's."""
    hit = np.isclose(values[:, None], paper[None, :], rtol=0.0, atol=1e-9)
    return np.where(hit.any(axis=1), hit.argmax(axis=1), -1)


def table4(
    lengths_m: ArrayLike = PAPER_LENGTHS_M,
    res_mm2_per_px: ArrayLike = PAPER_RES_MM2_PER_PX,
    models: Sequence[str | MapTimeModel] = DEFAULT_MODELS,
    setup: MissionSetup = PAPER_SETUP,
) -> Table4:
    """Compute Table 4 on the grid lengths x resolutions with the models, by name or given
    (a `MapTimeModel` object is used as is, without entering the registry)."""
    d = np.atleast_1d(_check_positive("lengths_m", lengths_m))
    r = np.atleast_1d(_check_positive("resolutions", res_mm2_per_px))
    chosen = [m if isinstance(m, MapTimeModel) else get_models([m])[0] for m in models]
    times = {m.name: m.map_time_min(d[None, :], r[:, None], setup) for m in chosen}
    li = _paper_lookup(d, PAPER_LENGTHS_M)
    ri = _paper_lookup(r, PAPER_RES_MM2_PER_PX)
    paper_t = np.full((r.size, d.size), np.nan)
    cell = (ri[:, None] >= 0) & (li[None, :] >= 0)
    rr, cc = np.nonzero(cell)
    paper_t[rr, cc] = PAPER_MAP_TIME_MIN[ri[rr], li[cc]]
    paper_robots = np.where(li >= 0, PAPER_ROBOTS[np.maximum(li, 0)], np.nan)
    paper_range = np.where(ri >= 0, PAPER_RANGE_M[np.maximum(ri, 0)], np.nan)
    return Table4(
        lengths_m=d,
        res_mm2_per_px=r,
        range_m=setup.camera.range_m(r),
        robots=robots_needed(d, setup.link_range_m),
        map_time_min=times,
        models=chosen,
        paper_range_m=paper_range,
        paper_robots=paper_robots.astype(np.float64),
        paper_map_time_min=paper_t,
        setup=setup,
    )
