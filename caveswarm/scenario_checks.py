"""Checks of a scenario's fields together: what each field allows alone is the schema's job
(`caveswarm.config`); these are the combinations that would otherwise fail deep inside a run.

`check(scenario)` runs at the end of `Scenario.from_dict`, so every scenario (a file, a
sweep's run, `--set`, the env's overrides) passes it before anything is built:
- the robot (team.robot, team.budget, the propellant and its load) is a valid SphereX;
- the robot fits the passages the cave is generated to clear (cave.robot_radius_m plus
  cave.clearance_margin_m);
- the mission's resolution is one a resting camera can reach (`mapping.standoff`);
- rock falls name a passage the cave has, at a station along it;
- planned losses name a mobile robot of the team;
- the radio's model takes its `radio.params` (names and values), as the world will build it.
A scenario with `cave.file` takes its geometry from the file, so the cave checks are left to
the world that loads it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from caveswarm.errors import ConfigError

if TYPE_CHECKING:
    from caveswarm.config import Scenario


def check(sc: Scenario) -> None:
    robot = _robot(sc)
    if sc.cave.file is None:
        spec = sc.cave.spec()
        _robot_fits(robot.radius_m, spec)
        _resolution_reachable(sc, robot.radius_m, spec)
        _rockfalls(sc, spec)
    _losses(sc)
    _radio(sc)


def _robot(sc: Scenario):
    from caveswarm.physics import MassBudget, SphereX

    team = sc.team
    try:
        budget = MassBudget(**team.budget)
        return SphereX(budget=budget, propellant=team.propellant,
                       propellant_kg=team.propellant_kg, **team.robot)  # fmt: skip
    except TypeError as exc:
        raise ConfigError("team", sorted({**team.robot, **team.budget}),
                          f"unknown robot or budget field ({exc})") from None  # fmt: skip
    except ConfigError as exc:
        field = {"robot.propellant_kg": "team.propellant_kg",
                 "robot.propellant": "team.propellant"}.get(exc.field)  # fmt: skip
        if field is None:
            field = "team." + exc.field.replace("mass_budget.", "budget.")
        raise ConfigError(field, exc.value, exc.allowed) from None


def _robot_fits(radius_m: float, spec) -> None:
    room = spec.robot_radius_m + spec.clearance_margin_m
    if radius_m > room + 1e-12:
        raise ConfigError(
            "team.robot.radius_m",
            radius_m,
            f"the cave is generated to clear a robot of at most {room:g} m (cave.robot_radius_m "
            f"{spec.robot_radius_m:g} + cave.clearance_margin_m {spec.clearance_margin_m:g}); "
            "set cave.robot_radius_m to the robot's radius",
        )


def _resolution_reachable(sc: Scenario, radius_m: float, spec) -> None:
    from caveswarm.mapping.camera import SphereXRig
    from caveswarm.mapping.standoff import nearest_view_m

    camera = SphereXRig().camera
    scales = [1.0] + ([spec.branch_scale] if spec.n_branches else [])
    nearest = min(
        nearest_view_m(
            spec.width_m * s,
            spec.height_m * s,
            spec.floor_fraction,
            spec.roof_exponent,
            radius_m,
            camera,
        )  # fmt: skip
        for s in scales
    )
    res = sc.mission.resolution_mm2_per_px
    reach = float(camera.range_m(res))
    if reach < nearest:
        finest = float(camera.res_mm2_per_px(nearest))
        raise ConfigError(
            "mission.resolution_mm2_per_px",
            res,
            f"the camera reaches {reach:.3f} m at this resolution, and no wall is nearer than "
            f"{nearest:.3f} m to a robot resting on the floor: must be at least "
            f"{math.ceil(finest * 1000) / 1000:g} mm^2/px in this cave",
        )


def _rockfalls(sc: Scenario, spec) -> None:
    n_passages = 1 + spec.n_branches
    for i, rock in enumerate(sc.faults.rockfalls):
        if rock.passage >= n_passages:
            raise ConfigError(
                f"faults.rockfalls.{i}.passage",
                rock.passage,
                f"the cave has passages 0 to {n_passages - 1} (0 the main one, then "
                f"cave.n_branches = {spec.n_branches} branches)",
            )
        length = spec.length_m if rock.passage == 0 else spec.branch_length_m
        if not 0.0 <= rock.station_m <= length:
            raise ConfigError(
                f"faults.rockfalls.{i}.station_m",
                rock.station_m,
                f"must be a station along passage {rock.passage}, in [0, {length:g}] m",
            )


def _losses(sc: Scenario) -> None:
    n = sc.team.n_robots
    if n == "auto":
        return  # the team's size is known once the cave's relay chain is planned (world)
    for i, loss in enumerate(sc.faults.losses):
        if loss.robot >= n - 2:
            raise ConfigError(
                f"faults.losses.{i}.robot",
                loss.robot,
                f"must be a mobile robot index in [0, {n - 3}] (team.n_robots = {n} counts "
                "Base 0 and Base 1)",
            )


def _radio(sc: Scenario) -> None:
    from caveswarm.radio.links import make_link_model

    radio = sc.radio
    params: dict = dict(radio.params)
    if radio.model == "disk_los":
        params["range_m"] = radio.range_m
    try:
        make_link_model(radio.model, **params)  # as `World.reseed` builds it (its rng aside)
    except ConfigError as exc:
        name = exc.field.removeprefix("radio").lstrip(".")
        field = "radio.range_m" if name == "range_m" else f"radio.params{'.' if name else ''}{name}"
        raise ConfigError(field, exc.value, exc.allowed) from None
