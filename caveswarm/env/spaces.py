"""Observation and action spaces of the caveswarm environment, and the maps to and from the World.

Observation: one float32 vector per agent (a mobile robot), `OBS_DIM` components, always inside
`observation_box()` (every component is clipped into its range; no NaN, no inf). Stations are
along the robot's own passage (m from its start, the skylight end on the main passage);
"ahead" is the direction of increasing station.

| # | name | meaning (units) | range |
|---|---|---|---|
| 0 | station_frac | station along own passage / passage length (-) | [0, 1] |
| 1 | offset_frac | lateral offset from the centreline / half cave width (-) | [-2, 2] |
| 2 | height_frac | (z - Base 1 z) / shaft depth (-); 1 on the rim, ~0 in the tube | [-2, 2] |
| 3 | on_surface | 1 if stowed at Base 0 on the rim (must descend first) | {0, 1} |
| 4 | alive | 1 unless failed (a failed robot's vector is all zeros) | {0, 1} |
| 5 | fuel_frac | propellant on board / full load (-) | [-1, 1] |
| 6 | busy_frac | time until free (s) / 600 s | [0, 1] |
| 7 | connected | 1 if it has a radio route to Base 0 | {0, 1} |
| 8 | hops_to_base_frac | links on its route to Base 0 / 32 (1 when disconnected) | [0, 1] |
| 9 | link_count_frac | radio links to other nodes / 8 | [0, 1] |
| 10 | best_link_quality | best packet delivery ratio among its links (0: no link) | [0, 1] |
| 11 | buffered_frac | bytes waiting in its buffer / buffer size | [0, 1] |
| 12 | imaged_ahead | target wall imaged at the resolution within 20 m ahead (-) | [0, 1] |
| 13 | imaged_behind | the same within 20 m behind (-) | [0, 1] |
| 14 | frontier_offset | (station of nearest not-yet-imaged target wall - own) (m) / 100 | [-1, 1] |
| 15 | has_frontier | 1 if its passage has target wall left to image | {0, 1} |
| 16 | mate_ahead_frac | distance to the nearest teammate ahead (m) / radio range | [0, 2] |
| 17 | mate_behind_frac | distance to nearest teammate or Base 1 behind (m) / radio range | [0, 2] |
| 18 | delivered_frac | team: target wall delivered to Base 0 (-) | [0, 1] |
| 19 | time_frac | mission clock / mission time limit (-) | [0, 1] |

Discrete actions (default), `N_ACTIONS` = 10:

| # | name          | order given to the World                                                  |
|---|---------------|---------------------------------------------------------------------------|
| 0 | hold          | HOLD for `hold_s` (10 s) and relay; a busy robot's only action            |
| 1 | fwd_3m        | HOP 3 m ahead along its passage (centreline, clamped to the passage end)  |
| 2 | fwd_10m       | HOP 10 m ahead                                                            |
| 3 | fwd_25m       | HOP 25 m ahead                                                            |
| 4 | back_3m       | HOP 3 m back                                                              |
| 5 | back_10m      | HOP 10 m back                                                             |
| 6 | back_25m      | HOP 25 m back                                                             |
| 7 | frontier      | HOP toward the nearest not-yet-imaged target wall (at most 25 m)          |
| 8 | panorama      | PANORAMA (60 s turret turn)                                               |
| 9 | descend       | DESCEND the skylight (only from the rim)                                  |

The mask (int8, 1 = feasible now) is exact by default (`exact_masks=True`): it is the
World's own answer (`World.hops_feasible`: its memoised hop planner against the propellant, the
cave's ceiling and any rock fall; `World.descent_feasible`), so the chosen hop is not planned
again when it is ordered. A busy robot may only `hold` (the World ignores orders to busy
robots). With `exact_masks=False` (one hop plan per chosen hop instead of seven per free robot)
hops are masked only where they have no target; a chosen hop the World would refuse is caught
before it is sent.
An action outside the mask is not sent and `infos[agent]["refused"]` says so: a free robot
holds instead; a busy robot (whose mask is hold alone) goes on with its macro-action.

Continuous actions (`action_type="box"`): Box([-1, -1, -1], [1, 1, 1]):
`[along, lateral, scan]`: `along * max_hop_m` (25 m) along the passage and `lateral` times the
usable half floor width; `scan > 0` takes a panorama instead (on the rim: descends). A hop
shorter than 0.5 m is a hold. Infeasible hops become holds, reported in `infos`.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

OBS_NAMES = (
    "station_frac", "offset_frac", "height_frac", "on_surface", "alive", "fuel_frac",
    "busy_frac", "connected", "hops_to_base_frac", "link_count_frac", "best_link_quality",
    "buffered_frac", "imaged_ahead", "imaged_behind", "frontier_offset", "has_frontier",
    "mate_ahead_frac", "mate_behind_frac", "delivered_frac", "time_frac",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)
OBS_LOW = np.array([0, -2, -2, 0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0], np.float32)
OBS_HIGH = np.array([1, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 1, 1], np.float32)

ACTION_NAMES = (
    "hold", "fwd_3m", "fwd_10m", "fwd_25m", "back_3m", "back_10m", "back_25m", "frontier",
    "panorama", "descend",
)  # fmt: skip
N_ACTIONS = len(ACTION_NAMES)
HOLD, FRONTIER, PANORAMA, DESCEND = 0, 7, 8, 9
HOP_DELTA_M = np.array([3.0, 10.0, 25.0, -3.0, -10.0, -25.0])  # actions 1..6


BUSY_SCALE_S = 600.0
HOPS_SCALE = 32.0
LINKS_SCALE = 8.0
FRONTIER_SCALE_M = 100.0
WINDOW_M = 20.0
BIN_M = 1.0
# A bin counts as imaged once this fraction of its target wall is imaged at the resolution.
FRONTIER_DONE_FRAC = 0.9


def observation_box() -> spaces.Box:
    return spaces.Box(OBS_LOW.copy(), OBS_HIGH.copy(), dtype=np.float32)


def discrete_action_space() -> spaces.Discrete:
    return spaces.Discrete(N_ACTIONS)


def box_action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
