"""Team policies: the paper's bucket brigade and baselines, all behind one `Policy` protocol."""

from caveswarm.policies.base import Policy
from caveswarm.policies.bucket_brigade import BucketBrigade
from caveswarm.policies.frontier import FrontierTeam
from caveswarm.policies.fuel_aware import FuelAwareTeam
from caveswarm.policies.random import RandomTeam

POLICIES = {
    "bucket_brigade": BucketBrigade,
    "fuel_aware": FuelAwareTeam,
    "frontier": FrontierTeam,
    "random": RandomTeam,
}

__all__ = ["POLICIES", "BucketBrigade", "FrontierTeam", "FuelAwareTeam", "Policy", "RandomTeam"]
