"""Robot status and the time accounting's activities: what each robot is doing, by its status,
whether it is busy and its action kind, as one table lookup."""

from __future__ import annotations

import numpy as np

from caveswarm.sim.actions import Act

STOWED, ACTIVE, FAILED = 0, 1, 2
STATUS_NAMES = ("stowed", "active", "failed")
# What each robot is doing, for the time accounting (index into World.time_in_s columns).
ACTIVITIES = (
    "waiting",
    "idle",
    "holding",
    "hopping",
    "imaging",
    "descending",
    "ascending",
    "failed",
)
# Activity of a busy robot by its action kind (index = Act value); idle otherwise.
ACTIVITY_OF = np.ones(max(a.value for a in Act) + 1, np.int64)
for _act, _activity in (
    (Act.HOLD, 2),
    (Act.HOP, 3),
    (Act.TRAVEL, 3),
    (Act.PANORAMA, 4),
    (Act.DESCEND, 5),
    (Act.ASCEND, 6),
):
    ACTIVITY_OF[_act] = _activity
# Activity by (status, busy, action kind + 1), so the time accounting is one lookup: failed
# robots are "failed", busy ones do their action's activity, free ones wait on the surface
# (stowed) or idle below.
ACTIVITY_BY_STATE = np.empty((3, 2, len(ACTIVITY_OF) + 1), np.int64)
ACTIVITY_BY_STATE[:, 0] = 1
ACTIVITY_BY_STATE[STOWED, 0] = 0
ACTIVITY_BY_STATE[:, 1, 0] = ACTIVITY_OF[0]  # Act.NONE counts as IDLE
ACTIVITY_BY_STATE[:, 1, 1:] = ACTIVITY_OF
ACTIVITY_BY_STATE[FAILED] = ACTIVITIES.index("failed")
