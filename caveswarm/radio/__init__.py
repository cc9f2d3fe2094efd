"""Radio: link models, the relay network and its data transport, relay-chain planning."""

from caveswarm.radio.links import (
    DEFAULT_RATE_BPS,
    LINK_MODELS,
    PAPER_RANGE_M,
    LinkModel,
    Links,
    LogDistanceParams,
    candidate_pairs,
    disk_los,
    log_distance,
    make_link_model,
)
from caveswarm.radio.network import (
    DROP_REASONS,
    Routes,
    Transport,
    adjacency,
    articulation_points,
    components,
    cut_off_counts,
    routes_to_base,
    to_networkx,
)
from caveswarm.radio.relays import RelayPlan, eq7_robots, plan_relays

__all__ = [
    "DEFAULT_RATE_BPS",
    "DROP_REASONS",
    "LINK_MODELS",
    "PAPER_RANGE_M",
    "LinkModel",
    "Links",
    "LogDistanceParams",
    "RelayPlan",
    "Routes",
    "Transport",
    "adjacency",
    "articulation_points",
    "candidate_pairs",
    "components",
    "cut_off_counts",
    "disk_los",
    "eq7_robots",
    "log_distance",
    "make_link_model",
    "plan_relays",
    "routes_to_base",
    "to_networkx",
]
