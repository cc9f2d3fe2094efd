"""The mission's event log: what each robot did, when, and how it turned out.

Events are plain rows (time, robot, action, outcome, detail); the log saves as JSON lines and
loads back, so a mission can be replayed into figures without simulating it again.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from caveswarm.atomic import atomic_write

# Robot id of events that belong to the whole mission rather than one robot.
MISSION = -1


@dataclass(frozen=True)
class Event:
    """One thing that happened: `robot` started or finished `action` at `t_s` with `outcome`.

    outcome is "started", "done", "refused", "failed", "delivered", ...; detail holds numbers
    (target, duration, propellant, reason) that figures and tests use.
    """

    t_s: float
    robot: int
    action: str
    outcome: str
    detail: dict[str, Any] = field(default_factory=dict)


class EventLog:
    """An append-only list of events with JSON-lines save and load."""

    def __init__(self, events: list[Event] | None = None) -> None:
        self.events: list[Event] = list(events or [])

    def add(self, t_s: float, robot: int, action: str, outcome: str, **detail: Any) -> Event:
        event = Event(float(t_s), int(robot), action, outcome, _plain(detail))
        self.events.append(event)
        return event

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def select(self, robot: int | None = None, action: str | None = None,
               outcome: str | None = None) -> list[Event]:
        return [e for e in self.events if (robot is None or e.robot == robot)
                and (action is None or e.action == action)
                and (outcome is None or e.outcome == outcome)]

    def save(self, path: str | os.PathLike) -> Path:
        """Write the log as JSON lines (one event per line), atomically."""

        def write(f) -> None:
            for e in self.events:
                f.write(json.dumps(asdict(e), sort_keys=True) + "\n")

        return atomic_write(path, write, field=None, mode="w")

    @classmethod
    def load(cls, path: str | os.PathLike) -> EventLog:
        with open(path) as f:
            return cls([Event(**json.loads(line)) for line in f if line.strip()])

    def digest(self) -> str:
        """A hash of the whole log: equal digests mean identical missions."""
        import hashlib

        h = hashlib.sha256()
        for e in self.events:
            h.update(json.dumps(asdict(e), sort_keys=True).encode())
        return h.hexdigest()


def _plain(detail: dict[str, Any]) -> dict[str, Any]:
    """Numpy scalars and arrays to plain Python, so events compare and serialise exactly."""
    out = {}
    for k, v in detail.items():
        if hasattr(v, "tolist"):
            v = v.tolist()
        out[k] = v
    return out
