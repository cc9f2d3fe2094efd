from dataclasses import dataclass, field

import numpy as np
import pytest

from caveswarm.errors import ConfigError
from caveswarm.navigation import boulder_hop_targets


@dataclass
class FlatFloorWithBoulders:
    """Plan-view stand-in: flat floor z = 0 everywhere, boulder spheres."""

    boulders: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def floor_z(self, xy):
        return np.zeros(len(np.atleast_2d(xy)))


def _discs(cave, zc, r=0.15, margin=0.10):
    b = cave.boulders
    return b[:, :2], np.sqrt(np.maximum((r + margin + b[:, 3]) ** 2 - (zc - b[:, 2]) ** 2, 0))


def _chords_clear(points, cen, rad):
    for a, b in zip(points[:-1], points[1:], strict=True):
        t = np.clip((cen - a) @ (b - a) / max((b - a) @ (b - a), 1e-18), 0, 1)
        d = np.linalg.norm(a + t[:, None] * (b - a) - cen, axis=1)
        if np.any(d <= rad):
            return False
    return True


def test_targets_go_around_boulders_and_end_at_goal():
    cave = FlatFloorWithBoulders(
        np.array([[5.0, 0.0, 0.0, 0.5], [8.0, 0.3, 0.1, 0.4], [8.6, -0.5, 0.0, 0.3]])
    )
    start, goal = np.array([2.0, 0.0, 0.15]), np.array([11.0, 0.0, 0.15])
    t = boulder_hop_targets(cave, start, goal, max_hop_m=2.0)
    assert np.allclose(t[-1], goal)
    pts = np.vstack([start, t])
    hop = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
    assert np.all(hop <= 2.0 + 1e-9)
    cen, rad = _discs(cave, 0.15)
    assert _chords_clear(pts[:, :2], cen, rad)
    assert np.allclose(t[:-1, 2], 0.15)  # dropped onto the floor
    # The straight line would have hit the first boulder.
    assert not _chords_clear(np.array([start[:2], goal[:2]]), cen, rad)


def test_no_boulders_gives_straight_hops():
    t = boulder_hop_targets(FlatFloorWithBoulders(), [0, 0, 0.15], [10, 0, 0.15], max_hop_m=3.0)
    assert np.allclose(t[:, 1], 0.0, atol=1e-6)
    assert len(t) == 4


def test_goal_inside_boulder_is_refused():
    cave = FlatFloorWithBoulders(np.array([[5.0, 0.0, 0.0, 0.5]]))
    with pytest.raises(ConfigError, match="goal"):
        boulder_hop_targets(cave, [0, 0, 0.15], [5.1, 0, 0.15])
