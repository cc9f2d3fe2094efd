"""Shared fixtures: a small generated cave (the real `Cave`) and an analytic box cave."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest


@dataclass
class _Spec:
    body: str = "mars"


@dataclass
class BoxCave:
    """Analytic straight tube for exact tests: floor z = 0, ceiling z = height_m,
    walls |y| <= width_m / 2, x in [0, length_m], ball obstacles ``balls`` (B,4) x y z R cut
    out of the free space. Implements the part of the `Cave` interface the planner uses."""

    length_m: float = 60.0
    width_m: float = 4.0
    height_m: float = 3.0
    balls: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    spec: _Spec = field(default_factory=_Spec)

    @property
    def boulders(self) -> np.ndarray:
        return self.balls

    def sdf(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 3)
        d = np.minimum.reduce(
            [
                p[:, 2],
                self.height_m - p[:, 2],
                0.5 * self.width_m - np.abs(p[:, 1]),
                p[:, 0],
                self.length_m - p[:, 0],
            ]
        )
        if len(self.balls):
            db = np.linalg.norm(p[:, None] - self.balls[None, :, :3], axis=2) - self.balls[:, 3]
            d = np.minimum(d, db.min(axis=1))
        return d

    def clearance(self, p: np.ndarray, upto: np.ndarray | None = None) -> np.ndarray:
        d = self.sdf(p)
        return d if upto is None else np.minimum(d, upto)

    def contains(self, p: np.ndarray) -> np.ndarray:
        return self.sdf(p) > 0

    def occluded(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        s = np.linspace(0.0, 1.0, 65)
        pts = a[:, None] + (b - a)[:, None] * s[None, :, None]
        return (self.sdf(pts.reshape(-1, 3)).reshape(len(a), -1) < 0).any(axis=1)

    def _inside_xy(self, xy):
        xy = np.asarray(xy, float).reshape(-1, 2)
        return (
            (xy[:, 0] >= 0) & (xy[:, 0] <= self.length_m) & (np.abs(xy[:, 1]) <= self.width_m / 2)
        )

    def floor_z(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float).reshape(-1, 2)
        z = np.zeros(len(xy))
        for x, y, zb, r in self.balls:
            d2 = r**2 - (xy[:, 0] - x) ** 2 - (xy[:, 1] - y) ** 2
            top = zb + np.sqrt(np.maximum(d2, 0.0))
            z = np.where((d2 > 0) & (top > z) & (zb - np.sqrt(np.maximum(d2, 0)) < 0.5), top, z)
        return np.where(self._inside_xy(xy), z, np.nan)

    def ceiling_z(self, xy: np.ndarray) -> np.ndarray:
        """Roof height, lowered under balls hanging from it (centre above mid-height)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        z = np.full(len(xy), self.height_m)
        for x, y, zb, r in self.balls:
            if zb < 0.5 * self.height_m:
                continue
            d2 = r**2 - (xy[:, 0] - x) ** 2 - (xy[:, 1] - y) ** 2
            z = np.where(d2 > 0, np.minimum(z, zb - np.sqrt(np.maximum(d2, 0.0))), z)
        return np.where(self._inside_xy(xy), z, np.nan)


@pytest.fixture(scope="session")
def box_cave() -> BoxCave:
    return BoxCave()


@pytest.fixture(scope="session")
def paper_cave():
    from caveswarm.cave import generate, preset

    return generate(preset("paper", length_m=120.0), seed=7)
