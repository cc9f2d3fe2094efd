"""The observer's compiled teammate kernel against a plain numpy reference."""

from __future__ import annotations

import numpy as np

from caveswarm.env.observer import _nearest_mates


def reference_nearest_mates(pos, station, passage, alive, base1, far):
    """For each robot, the nearest alive teammate on its passage more than 1e-6 m ahead of it
    (station), and the nearest not ahead or Base 1, capped at `far` (m): all pairs at once."""
    d = pos[:, None, :] - pos[None, :, :]
    dist = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2])
    mate = (passage[:, None] == passage[None, :]) & alive[None, :]
    np.fill_diagonal(mate, False)
    ds = station[None, :] - station[:, None]
    ahead = np.where(mate & (ds > 1e-6), dist, np.inf).min(axis=1)
    behind = np.where(mate & (ds <= 1e-6), dist, np.inf).min(axis=1)  # NaN station: neither
    b = pos - base1
    to_base = np.sqrt(b[:, 0] * b[:, 0] + b[:, 1] * b[:, 1] + b[:, 2] * b[:, 2])
    return np.minimum(ahead, far), np.minimum(np.minimum(behind, to_base), far)


def test_nearest_mates_equals_the_numpy_reference():
    rng = np.random.default_rng(7)
    for n in (1, 2, 5, 36, 80):
        pos = rng.uniform(-40.0, 40.0, (n, 3))
        station = rng.uniform(0.0, 100.0, n)
        station[rng.random(n) < 0.1] = np.nan  # robots not on a passage
        station[: n // 3] = station[0]  # ties: the same station is "behind"
        passage = rng.integers(0, 3, n)
        alive = rng.random(n) < 0.8
        base1 = rng.uniform(-5.0, 5.0, 3)
        far = 60.0
        got = _nearest_mates(pos, station, passage, alive, base1, far)
        want = reference_nearest_mates(pos, station, passage, alive, base1, far)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=0.0)
        assert (got[0] <= far).all() and (got[1] <= far).all()
