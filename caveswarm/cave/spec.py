"""`CaveSpec`: the validated parameters of a procedural lava tube, and the named presets.

Every length is in metres. A spec is frozen; `dataclasses.replace` (or `preset(name, **overrides)`)
makes variants, and validation runs on every construction, so an invalid spec cannot exist.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from caveswarm.cave.section import section_profile
from caveswarm.errors import ConfigError

# Slack of the face bound over one ring cell's diagonal: rings stretch on the outside of bends and
# where roughness pushes them apart, and those faces are as the sampling meant them.
_EDGE_SLACK = 1.25

BODIES = ("mars", "moon", "earth")


@dataclass(frozen=True)
class CaveSpec:
    """Geometry of one lava tube with a vertical skylight entrance at station 0.

    The main tube runs from just behind the skylight (station < 0) to station `length_m`.
    Its cross-section is a flat floor of `floor_fraction * width_m` under an arched roof (a
    superellipse of exponent `roof_exponent`: 2 is elliptical, larger is boxier), the shape of
    lava tubes whose floors are solidified lava lakes and whose roofs are crusted arches.
    """

    body: str = "mars"
    length_m: float = 1000.0
    width_m: float = 4.0
    height_m: float = 3.0
    floor_fraction: float = 0.8
    roof_exponent: float = 2.0
    # Plan-view meander: ratio of passage length to straight-line distance, and the tightest bend.
    sinuosity: float = 1.0
    min_bend_radius_m: float = 20.0
    meander_wavelength_m: float = 120.0
    # Mean slope along the main passage (rise over run; negative runs downhill into the cave).
    grade: float = 0.0
    roughness_amp_m: float = 0.0
    roughness_wavelength_m: float = 2.0
    n_branches: int = 0
    branch_length_m: float = 100.0
    branch_scale: float = 0.7
    skylight_depth_m: float = 10.0
    skylight_radius_m: float = 2.5
    boulders_per_100m: float = 0.0
    boulder_radius_min_m: float = 0.15
    boulder_radius_max_m: float = 0.5
    # Robot envelope the cave must keep clear along every centreline (SphereX: 0.30 m sphere).
    robot_radius_m: float = 0.15
    clearance_margin_m: float = 0.05
    # Mesh density: ring spacing along the passage and vertices per ring.
    station_step_m: float = 0.5
    ring_vertices: int = 48

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def robot_clearance_m(self) -> float:
        """Radius of the free ball every centreline point must have (robot radius plus margin)."""
        return self.robot_radius_m + self.clearance_margin_m

    @property
    def ring_spacing_m(self) -> float:
        """Spacing of the ring vertices around the main passage's smooth section (m): its
        perimeter over `ring_vertices`."""
        y, z = section_profile(
            self.width_m, self.height_m, self.floor_fraction, self.roof_exponent, self.ring_vertices
        )
        return float(np.sum(np.hypot(y - np.roll(y, 1), z - np.roll(z, 1)))) / self.ring_vertices

    @property
    def max_edge_m(self) -> float:
        """The longest edge a generated mesh may have (m), guaranteed whatever the boolean library
        does: 1.25 x the diagonal of one ring cell, sqrt(station_step_m^2 + ring_spacing_m^2).

        So every face fits in a disc of radius max_edge_m / sqrt(3) and its area is at most
        sqrt(3)/4 max_edge_m^2 (docs/model/cave.md).
        """
        return _EDGE_SLACK * math.hypot(self.station_step_m, self.ring_spacing_m)

    def to_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, object], where: str = "cave") -> CaveSpec:
        """Build from a plain mapping (e.g. a TOML table), naming unknown keys as `where.key`."""
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise ConfigError(
                    f"{where}.{key}", data[key], f"unknown field; known: {sorted(known)}"
                )
        return cls(**data)


def _check(
    field: str, value: float, lo: float | None = None, hi: float | None = None, why: str = ""
) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None and value < lo:
        ok = False
    if ok and hi is not None and value > hi:
        ok = False
    if not ok:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ConfigError(f"cave.{field}", value, f"must be a number in [{lo_s}, {hi_s}]{why}")


def _validate(s: CaveSpec) -> None:
    if s.body not in BODIES:
        raise ConfigError("cave.body", s.body, f"must be one of {', '.join(BODIES)}")
    _check("robot_radius_m", s.robot_radius_m, 0.01, 5.0)
    _check("clearance_margin_m", s.clearance_margin_m, 0.0, 5.0)
    _check("length_m", s.length_m, 10.0, 200_000.0)
    _check("roughness_amp_m", s.roughness_amp_m, 0.0, 5.0)
    _check(
        "roughness_wavelength_m",
        s.roughness_wavelength_m,
        2.0 * s.station_step_m,
        1000.0,
        " (at least two mesh rings per wavelength)",
    )
    # The centreline sits at the widest level of the section; it needs the robot's clearance on
    # every side even where roughness pushes the wall inward.
    need = 2.0 * (s.robot_clearance_m + s.roughness_amp_m) + 0.1
    _check(
        "width_m",
        s.width_m,
        need,
        500.0,
        " (robot diameter plus margin plus twice the roughness, and at most 500 m)",
    )
    _check(
        "height_m",
        s.height_m,
        need,
        300.0,
        " (robot diameter plus margin plus twice the roughness, and at most 300 m)",
    )
    _check("floor_fraction", s.floor_fraction, 0.0, 0.95)
    _check("roof_exponent", s.roof_exponent, 1.5, 8.0)
    _check("sinuosity", s.sinuosity, 1.0, 1.8)
    _check(
        "min_bend_radius_m",
        s.min_bend_radius_m,
        0.6 * s.width_m + s.roughness_amp_m,
        1e5,
        " (a bend must be wider than the passage: at least 0.6 x width plus roughness)",
    )
    _check(
        "meander_wavelength_m",
        s.meander_wavelength_m,
        4.0 * s.width_m,
        1e5,
        " (at least 4 passage widths)",
    )
    _check("grade", s.grade, -0.3, 0.3)
    if not isinstance(s.n_branches, int) or isinstance(s.n_branches, bool):
        raise ConfigError("cave.n_branches", s.n_branches, "must be a whole number in [0, 200]")
    _check("n_branches", s.n_branches, 0, 200)
    _check(
        "branch_length_m",
        s.branch_length_m,
        5.0 * s.width_m,
        50_000.0,
        " (at least 5 passage widths)",
    )
    _check("branch_scale", s.branch_scale, 0.3, 1.0)
    if s.n_branches and s.branch_scale * min(s.width_m, s.height_m) < need:
        raise ConfigError(
            "cave.branch_scale",
            s.branch_scale,
            f"branches would be narrower than the robot needs ({need:.2f} m)",
        )
    _check(
        "skylight_depth_m",
        s.skylight_depth_m,
        s.height_m + 1.0,
        2000.0,
        " (deeper than the passage is high, plus 1 m of roof)",
    )
    _check("skylight_radius_m", s.skylight_radius_m, s.robot_clearance_m + 0.5, 500.0)
    _check("boulders_per_100m", s.boulders_per_100m, 0.0, 500.0)
    _check("boulder_radius_min_m", s.boulder_radius_min_m, 0.05, 50.0)
    _check(
        "boulder_radius_max_m",
        s.boulder_radius_max_m,
        s.boulder_radius_min_m,
        50.0,
        " (at least boulder_radius_min_m)",
    )
    _check("station_step_m", s.station_step_m, 0.05, 10.0)
    if not isinstance(s.ring_vertices, int) or isinstance(s.ring_vertices, bool):
        raise ConfigError("cave.ring_vertices", s.ring_vertices, "must be a whole number")
    _check("ring_vertices", s.ring_vertices, 12, 512)


# Presets grounded in real dimensions (see docs/model/cave.md for the sources).
PRESETS: dict[str, dict[str, object]] = {
    # The paper's Table 4 geometry: a straight 4 m x 3 m tube under a vertical entrance.
    "paper": dict(
        body="mars",
        length_m=1000.0,
        width_m=4.0,
        height_m=3.0,
        sinuosity=1.0,
        skylight_depth_m=10.0,
        skylight_radius_m=2.5,
    ),
    # A terrestrial tube near the median of surveyed ones (width 5.5 m, width/height 1.8), with
    # the meanders, side passages and breakdown such tubes have.
    "earth_analogue": dict(
        body="earth",
        length_m=1000.0,
        width_m=5.5,
        height_m=3.1,
        sinuosity=1.12,
        min_bend_radius_m=15.0,
        meander_wavelength_m=150.0,
        grade=-0.02,
        roughness_amp_m=0.12,
        roughness_wavelength_m=2.5,
        n_branches=3,
        branch_length_m=120.0,
        skylight_depth_m=8.0,
        skylight_radius_m=3.0,
        boulders_per_100m=4.0,
        boulder_radius_max_m=0.6,
    ),
    # Pavonis Mons skylight: about 35 m wide and 20 m deep, over a wide Martian tube.
    "mars_pavonis": dict(
        body="mars",
        length_m=1500.0,
        width_m=25.0,
        height_m=15.0,
        sinuosity=1.08,
        min_bend_radius_m=80.0,
        meander_wavelength_m=500.0,
        grade=-0.01,
        roughness_amp_m=0.4,
        roughness_wavelength_m=6.0,
        n_branches=2,
        branch_length_m=300.0,
        skylight_depth_m=20.0,
        skylight_radius_m=17.5,
        boulders_per_100m=6.0,
        boulder_radius_min_m=0.3,
        boulder_radius_max_m=2.0,
        station_step_m=1.0,
        ring_vertices=64,
    ),
    # Marius Hills skylight: about 65 m wide and 80 to 88 m deep, over a large lunar tube.
    "moon_marius": dict(
        body="moon",
        length_m=2000.0,
        width_m=60.0,
        height_m=30.0,
        sinuosity=1.05,
        min_bend_radius_m=200.0,
        meander_wavelength_m=1200.0,
        grade=-0.005,
        roughness_amp_m=0.8,
        roughness_wavelength_m=12.0,
        n_branches=1,
        branch_length_m=500.0,
        skylight_depth_m=85.0,
        skylight_radius_m=32.5,
        boulders_per_100m=5.0,
        boulder_radius_min_m=0.5,
        boulder_radius_max_m=4.0,
        station_step_m=2.0,
        ring_vertices=64,
    ),
    # Kazumura Cave, Hawaii: 65.5 km of tube, to prove the generator scales.
    "kazumura": dict(
        body="earth",
        length_m=65_500.0,
        width_m=6.0,
        height_m=4.0,
        sinuosity=1.1,
        min_bend_radius_m=20.0,
        meander_wavelength_m=200.0,
        grade=-0.02,
        roughness_amp_m=0.1,
        roughness_wavelength_m=4.0,
        n_branches=20,
        branch_length_m=400.0,
        skylight_depth_m=10.0,
        skylight_radius_m=3.0,
        boulders_per_100m=1.0,
        boulder_radius_max_m=0.6,
        station_step_m=1.5,
        ring_vertices=24,
    ),
}


def preset(name: str, **overrides: object) -> CaveSpec:
    """The named preset with any fields overridden; unknown names raise `ConfigError`."""
    if name not in PRESETS:
        raise ConfigError("cave.preset", name, f"must be one of {', '.join(PRESETS)}")
    return CaveSpec.from_dict({**PRESETS[name], **overrides})
