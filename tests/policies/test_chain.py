"""The relay slots a scripted team holds form a chain: every slot hears its parent."""

from __future__ import annotations

import numpy as np
import pytest

from caveswarm.config import Scenario
from caveswarm.policies.chain import chain_slots
from caveswarm.sim.world import World


@pytest.mark.parametrize(
    "overrides",
    [
        # Meanders, boulders and two side passages: links limited by sight, not range.
        {
            "cave.preset": "earth_analogue",
            "cave.length_m": 300.0,
            "cave.n_branches": 2,
            "cave.branch_length_m": 60.0,
            "seed": 5,
        },
        {"cave.length_m": 250.0},  # the paper's straight tube: links limited by range
    ],
)
def test_every_slot_hears_its_parent(overrides):
    """Shifting every planned station back by 0.1 m per link kept the links in range on a
    straight tube, but at bends it lost the sight lines the plan had found, and branch slots
    moved away from the main-passage relay they hear: earth_analogue's chain broke in
    several places and most of its images never reached Base 0."""
    sc = Scenario.load("paper_250m").with_overrides({"team.n_robots": 5, **overrides})
    w = World(sc)
    ch = chain_slots(w)
    hears = np.where(
        ch.parent[:, None] >= 0, ch.point[np.maximum(ch.parent, 0)], w.cave.base1[None]
    )
    dist = np.linalg.norm(ch.point - hears, axis=1)
    assert (dist <= sc.radio.range_m - 0.1 + 1e-9).all(), dist.max()
    assert not w.cave.occluded(ch.point, hears).any()
    # ... and still does when either robot lands a few cm off (relays re-hop to within 5 cm).
    rng = np.random.default_rng(0)
    for _ in range(8):
        da, db = (rng.uniform(-0.05, 0.05, ch.point.shape) for _ in range(2))
        assert not w.cave.occluded(ch.point + da, hears + db).any()
    assert np.isfinite(ch.point).all()
