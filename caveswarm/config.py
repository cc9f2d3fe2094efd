"""Scenarios: one validated description of a mission, from TOML or Python.

A scenario names the cave (a preset with overrides, or a saved cave file), the team, the radio,
the cameras, the mission goal, the faults and the seed. Validation happens here, at the
boundary: any bad value raises `ConfigError` naming its dotted path (``team.n_robots``), the
value and what is allowed. What depends on more than the scenario is checked where it is
known: the World checks the team size against the cave (``n_robots = "auto"`` is resolved
there), the free-form ``team.robot`` fields when it builds the robot (`SphereX`), and the
lower layers check their own arguments, since they are also called without a scenario.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from caveswarm.cave.spec import PRESETS, CaveSpec, preset
from caveswarm.errors import ConfigError
from caveswarm.inputs import read_text

# The shipped scenarios are package data (caveswarm/scenarios, a link to the checkout's
# scenarios/ folder, copied into wheels); a checkout whose link did not survive uses scenarios/.
_PKG = Path(__file__).resolve().parent
SCENARIO_DIR = _PKG / "scenarios" if (_PKG / "scenarios").is_dir() else _PKG.parent / "scenarios"

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class _Section(BaseModel):
    # strict: no silent coercion (`seed = false` is not 0, `buffer_bytes = 1e23` not an int,
    # `in_flight = 1` not true); whole numbers are still accepted where a float is wanted.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class CaveSection(_Section):
    """The cave: a preset and overrides of any `CaveSpec` field, or a saved cave (`file`)."""

    model_config = ConfigDict(extra="allow", frozen=True, strict=True)
    preset: str = "paper"
    file: str | None = None

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, v: str) -> str:
        if v not in PRESETS:
            raise ValueError(f"must be one of {', '.join(PRESETS)}")
        return v

    def overrides(self) -> dict[str, Any]:
        return dict(self.model_extra or {})

    def spec(self) -> CaveSpec:
        """The validated `CaveSpec` (raises `ConfigError` naming `cave.<field>`)."""
        return preset(self.preset, **self.overrides())


class TeamSection(_Section):
    """The robots: how many (or "auto": the relay chain the cave needs, eq. 7 on a straight
    tube), their propellant and load, and overrides of the SphereX body and mass budget."""

    n_robots: int | Literal["auto"] = "auto"
    propellant: str = "kerosene/H2O2"
    propellant_kg: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.5
    robot: dict[str, float] = Field(default_factory=dict)
    budget: dict[str, float] = Field(default_factory=dict)
    # False: propellant is still counted but never refuses a burn (a robot may go below empty);
    # the paper's Table 4 ignores propellant, and this shows how much it would have needed.
    propellant_limit: bool = True
    # How hops land (`caveswarm.physics.mobility`, docs/model/physics.md "Mobility modes"):
    # a braking burn to rest, a burn only down to the safe impact speed, or bounce and roll on.
    mobility: Literal["propulsive", "passive", "bounce"] = "propulsive"

    @field_validator("n_robots", mode="before")
    @classmethod
    def _team_size(cls, v: object) -> object:
        whole = isinstance(v, int) and not isinstance(v, bool)
        if v != "auto" and not (whole and 3 <= v <= 10_000):
            raise ValueError(
                'must be "auto" or a whole number in [3, 10000] (Base 0, Base 1 and at least '
                "one mobile robot)"
            )
        return v


class RadioSection(_Section):
    """Link model (`disk_los`, the paper's, or `log_distance`), range and model parameters."""

    model: Literal["disk_los", "log_distance"] = "disk_los"
    range_m: Annotated[float, Field(ge=1.0, le=100_000.0)] = 30.0  # as `radio.plan_relays`
    # At most 2^48 bytes (256 TiB) a robot: 10,000 robots' buffers still sum within int64.
    buffer_bytes: Annotated[int, Field(ge=0, le=2**48)] = 512 * 1024 * 1024
    params: dict[str, float] = Field(default_factory=dict)


class CameraSection(_Section):
    """Coverage criterion (`range`: the paper's; `footprint`: incidence included), imaging
    during hops, and image compression (raw bytes over stored bytes)."""

    criterion: Literal["range", "footprint"] = "range"
    in_flight: bool = False
    compression: Annotated[float, Field(ge=1.0, le=1000.0)] = 10.0


class MissionSection(_Section):
    """Goal: wall fraction to map at or better than a resolution, and limits."""

    resolution_mm2_per_px: Annotated[float, Field(gt=0.0, le=1000.0)] = 5.0
    coverage_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.95
    # At most 30 days: a team that idles is stepped to its limit (earth_analogue's week takes
    # minutes), so an unbounded limit would never end.
    time_limit_s: Annotated[float, Field(gt=0.0, le=30 * 24 * 3600.0)] = 7 * 24 * 3600.0
    policy: str = "bucket_brigade"
    policy_params: dict[str, Any] = Field(default_factory=dict)
    # How the team's operation is sequenced: "parallel" (relays fly to their slots while the
    # explorer maps) or "paper" (the chain laid one relay at a time first, then the explorer
    # maps: the reading of the paper's eq. 8-9 that its Table 4 implies; policies/paper_ops.py).
    operations: Literal["parallel", "paper"] = "parallel"


class RockFall(_Section):
    t_s: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    station_m: Annotated[float, Field(allow_inf_nan=False)]
    passage: Annotated[int, Field(ge=0)] = 0


class RobotLoss(_Section):
    """A planned loss: robot `robot` (0-based, mobile robots) fails at `t_s`."""

    t_s: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    robot: Annotated[int, Field(ge=0)]


class FaultSection(_Section):
    """Seeded faults: random robot failures (mean time between failures per robot), hard-landing
    damage, radio loss, planned losses and rock falls that close a passage section."""

    robot_mtbf_s: Annotated[float, Field(gt=0.0)] = math.inf
    hard_landing_failure_prob: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    radio_mtbf_s: Annotated[float, Field(gt=0.0)] = math.inf
    losses: list[RobotLoss] = Field(default_factory=list)
    rockfalls: list[RockFall] = Field(default_factory=list)


class Scenario(_Section):
    """A whole mission. `Scenario.load(path)` reads TOML; `scenario.cave.spec()` is the cave."""

    name: str = "scenario"
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    cave: CaveSection = Field(default_factory=CaveSection)
    team: TeamSection = Field(default_factory=TeamSection)
    radio: RadioSection = Field(default_factory=RadioSection)
    camera: CameraSection = Field(default_factory=CameraSection)
    mission: MissionSection = Field(default_factory=MissionSection)
    faults: FaultSection = Field(default_factory=FaultSection)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Validate a plain mapping; errors become one `ConfigError` naming the dotted field."""
        try:
            scenario = cls.model_validate(data)
        except ValidationError as exc:
            raise _config_error(exc) from None
        scenario.cave.spec()  # the cave's own validation names `cave.<field>`
        from caveswarm.scenario_checks import check  # the fields together (imports physics)

        check(scenario)
        return scenario

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read a scenario TOML file (or a name from `scenarios/`, e.g. "paper_1km")."""
        path = Path(path)
        if not path.suffix and not path.exists():
            path = SCENARIO_DIR / f"{path}.toml"
        try:
            data = tomllib.loads(read_text(path, "scenario", "scenario file"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("scenario", str(path), f"is not valid TOML ({exc})") from None
        return cls.from_dict(data)

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with dotted-path overrides applied, e.g. {"cave.length_m": 500, "seed": 3}."""
        data = self.model_dump()
        for dotted, value in overrides.items():
            keys = dotted.split(".")
            node = data
            for key in keys[:-1]:
                if not isinstance(node.get(key), dict):
                    raise ConfigError(dotted, value, f"{key!r} is not a section of a scenario")
                node = node[key]
            node[keys[-1]] = value
        return Scenario.from_dict(data)


def _config_error(exc: ValidationError) -> ConfigError:
    err = exc.errors()[0]
    field = ".".join(str(p) for p in err["loc"]) or "scenario"
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        msg = "unknown field"
    return ConfigError(field, err.get("input"), msg.removeprefix("Value error, "))
