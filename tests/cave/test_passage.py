"""Places along the passages (`cave.passage`): the requested station and offset, resting on
the floor, clamped to the passage's ends, the same row by row from stations as from points."""

from __future__ import annotations

import numpy as np

from caveswarm.cave.passage import along_passage, along_stations, passage_groups


def _points_on(cave, rng, per_passage=12):
    """Resting points near the floor of every passage (so batches span several passages)."""
    pts = np.concatenate(
        [p.floor[rng.integers(5, len(p.floor) - 5, per_passage)] for p in cave.passages]
    )
    return pts + [0.0, 0.0, 0.15]


def test_targets_land_at_the_asked_station_and_offset_on_the_floor(rich_cave):
    rng = np.random.default_rng(4)
    pts = _points_on(rich_cave, rng)
    radius = 0.15
    station, _, passage = rich_cave.locate(pts)
    delta = rng.uniform(-5.0, 5.0, len(pts))
    offset = rng.uniform(-0.8, 0.8, len(pts))
    got = along_passage(rich_cave, pts, delta, offset, radius)
    ok = np.isfinite(got).all(axis=1)
    assert ok.mean() > 0.9
    s2, off2, p2 = rich_cave.locate(got[ok])
    # Where no passage turns sharply, the point found is where it was asked for.
    end = np.array([rich_cave.passages[k].station_m[-1] for k in passage[ok]])
    want = np.clip(station[ok] + delta[ok], 0.0, end)
    assert (p2 == passage[ok]).mean() > 0.95
    same = p2 == passage[ok]
    assert np.median(np.abs(s2[same] - want[same])) < 0.05
    assert np.median(np.abs(off2[same] - offset[ok][same])) < 0.05
    # The robot's centre rests `radius` above the floor under it.
    floor = rich_cave.floor_z(got[ok][:, :2])
    np.testing.assert_allclose(got[ok][:, 2] - floor, radius, atol=0.02)


def test_station_is_clamped_to_the_passage_ends(paper_cave):
    p = paper_cave.passages[0]
    pts = paper_cave.floor_point(np.array([10.0, p.station_m[-1] - 10.0]), 0) + [0, 0, 0.15]
    got = along_passage(paper_cave, pts, np.array([-1e4, 1e4]), 0.0, 0.15)
    ends = paper_cave.floor_point(np.array([p.station_m[0], p.station_m[-1]]), 0) + [0, 0, 0.15]
    np.testing.assert_allclose(got, ends)


def test_from_stations_is_the_same_row_by_row(rich_cave):
    rng = np.random.default_rng(5)
    pts = _points_on(rich_cave, rng)
    delta = rng.uniform(-20.0, 20.0, len(pts))
    ref = along_passage(rich_cave, pts, delta, 0.3, 0.2)
    station, _, passage = rich_cave.locate(pts)
    assert len(np.unique(passage)) > 1
    np.testing.assert_array_equal(along_stations(rich_cave, station, passage, delta, 0.3, 0.2), ref)
    for k, sel in passage_groups(passage):
        rows = np.flatnonzero(sel)
        assert (passage[rows] == k).all()
        got = along_stations(rich_cave, station[rows], passage[rows], delta[rows], 0.3, 0.2)
        np.testing.assert_array_equal(got, ref[rows])


def test_passage_groups_cover_every_row_once():
    assert passage_groups(np.zeros(0, np.int64)) == []
    assert passage_groups(np.array([2, 2, 2])) == [(2, slice(None))]
    groups = passage_groups(np.array([0, 1, 0, 3]))
    assert [k for k, _ in groups] == [0, 1, 3]
    assert sum(int(m.sum()) for _, m in groups) == 4
