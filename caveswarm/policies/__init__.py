"""Team policies: the paper's bucket brigade and baselines, all behind one `Policy` protocol."""

from caveswarm.policies.base import Policy
from caveswarm.policies.bucket_brigade import BucketBrigade
from caveswarm.policies.frontier import FrontierTeam
from caveswarm.policies.fuel_aware import FuelAwareTeam
from caveswarm.policies.paper_ops import PaperOps
from caveswarm.policies.random import RandomTeam

POLICIES = {
    "bucket_brigade": BucketBrigade,
    "fuel_aware": FuelAwareTeam,
    "frontier": FrontierTeam,
    "random": RandomTeam,
}
# mission.operations: how a team policy is sequenced ("parallel": the policy alone).
OPERATIONS = {"paper": PaperOps}

__all__ = [
    "OPERATIONS",
    "POLICIES",
    "BucketBrigade",
    "FrontierTeam",
    "FuelAwareTeam",
    "PaperOps",
    "Policy",
    "RandomTeam",
]
