"""Headline figures of a mission: what `World.summary` reports (and the CLI and sweeps print)."""

from __future__ import annotations

import numpy as np

from caveswarm.sim.activity import FAILED


def mission_summary(world) -> dict[str, float]:
    """Headline figures of `world`'s mission so far."""
    ledger = world.transport.ledger()
    panoramas = world.log.select(action="panorama", outcome="done")
    return {
        "time_s": world.t,
        "outcome": world.outcome or "running",
        "robots": world.n_total,
        "mobile_robots": world.n,
        "failed": int((world.status == FAILED).sum()),
        "delivered_fraction": world.delivered_fraction,
        "imaged_fraction": float(
            world.coverage.fraction_mapped(world.res_target, world.target_mask)
        ),
        "fuel_used_kg": float(world.robot.propellant_kg * world.n - world.fuel_kg.sum()),
        "fuel_shortfall_kg": float(np.maximum(-world.fuel_kg, 0.0).sum()),
        "robots_short_of_fuel": int((world.fuel_kg < 0).sum()),
        "max_fuel_used_kg": float((world.robot.propellant_kg - world.fuel_kg).max()),
        "last_delivery_s": world.last_delivery_s,
        # When the mapping was done: the goal reached, or else the last image home.
        "map_time_s": world.t if world.outcome == "complete" else world.last_delivery_s,
        "bytes_generated": int(ledger["generated"]),
        "bytes_delivered": int(ledger["delivered"]),
        "bytes_dropped": int(sum(ledger["dropped"].values())),
        "bytes_buffered": int(ledger["buffered"]),
        "panoramas": len(panoramas),
        "last_image_s": max((e.t_s for e in panoramas), default=0.0),
        "hops": len(world.log.select(action="hop", outcome="started"))
        + sum(e.detail["legs"] for e in world.log.select(action="travel", outcome="started")),
        "hard_landings": world.hard_landings,
    }
