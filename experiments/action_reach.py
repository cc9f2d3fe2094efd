"""How much of a task's target wall the discrete action set can ever image.

    python experiments/action_reach.py --variant straight_60m_5

The discrete hops (actions 1-7) all land on the passage centreline (docs/env.md, "Actions"), so a
discrete policy takes its panoramas from the centreline. This prints the share of the target
wall area that could be imaged at the target resolution from any resting point of the World's
lattice, and from its centreline points alone, by the test the scripted team's stop planner
uses (`StopPlanner._seen`: the camera rig's reach at the resolution's range). With the team
reward `imaged * I + delivered * D` (per cent) and D <= I, a discrete policy's return is at most
(imaged weight + delivered weight) x the centreline share.
"""

from __future__ import annotations

import argparse

import numpy as np
import rl_eval


def reach(variant: str, seed: int = 10_000, overrides: dict | None = None) -> dict[str, float]:
    from caveswarm.env import parallel_env
    from caveswarm.policies.moves import StopPlanner

    penv = parallel_env(variant, **(overrides or {}))
    penv.reset(seed=seed)
    w = penv.world
    planner = StopPlanner(w)
    _, offset, _ = w.cave.locate(w.rest_points)
    seen = planner._seen(w.rest_points, w.rest_tangents)

    def share(points: np.ndarray) -> float:
        hit = np.zeros(len(planner.faces), bool)
        for i in np.flatnonzero(points):
            hit[seen[i]] = True
        return float(planner.area[hit].sum() / planner.area.sum())

    rc = penv.rewards_tracker.config
    centre = share(np.abs(offset) < 0.2)  # the lattice's centreline column (0 m offset)
    return {"range_m": planner.range_m, "all": share(np.ones(len(seen), bool)),
            "centreline": centre, "cap": 100.0 * (rc.imaged + rc.delivered) * centre}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="straight_60m_5")
    ap.add_argument("--set", nargs="*", default=[], help="overrides, e.g. cave.length_m=120.0")
    args = ap.parse_args()
    r = reach(args.variant, overrides=rl_eval.parse_overrides(args.set))
    print(f"imaging range at the target resolution {r['range_m']:.2f} m; target wall that could "
          f"be imaged: {100 * r['all']:.1f} % from the whole resting lattice, "
          f"{100 * r['centreline']:.1f} % from the centreline; a discrete policy's team return "
          f"is at most {r['cap']:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
