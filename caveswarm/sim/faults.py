"""Seeded faults: when robots and radios fail, which landings break robots, where rock falls.

Everything is drawn up front from the world's fault stream, so a mission's faults depend only
on the scenario and seed, not on what the robots do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from caveswarm.config import FaultSection
from caveswarm.errors import ConfigError


@dataclass(frozen=True)
class FaultSchedule:
    """Failure times (s) per mobile robot (inf: never), and rock falls (t_s, passage, station)."""

    robot_fail_s: np.ndarray
    radio_fail_s: np.ndarray
    rockfalls: tuple[tuple[float, int, float], ...]
    hard_landing_failure_prob: float

    def next_time(self, after_s: float) -> float:
        """The earliest scheduled fault strictly after `after_s` (inf if none)."""
        times = np.concatenate([self.robot_fail_s, self.radio_fail_s,
                                [t for t, _, _ in self.rockfalls]])
        later = times[times > after_s]
        return float(later.min()) if later.size else math.inf


def draw_faults(faults: FaultSection, n_robots: int, rng: np.random.Generator) -> FaultSchedule:
    """Random failures are exponential with the given mean time between failures (a constant
    failure rate, the textbook reliability model); planned losses override them."""
    robot = (rng.exponential(faults.robot_mtbf_s, n_robots) if math.isfinite(faults.robot_mtbf_s)
             else np.full(n_robots, math.inf))
    radio = (rng.exponential(faults.radio_mtbf_s, n_robots) if math.isfinite(faults.radio_mtbf_s)
             else np.full(n_robots, math.inf))
    for i, loss in enumerate(faults.losses):
        if loss.robot >= n_robots:
            raise ConfigError(f"faults.losses.{i}.robot", loss.robot,
                              f"must be a mobile robot index in [0, {n_robots - 1}]")
        robot[loss.robot] = min(robot[loss.robot], loss.t_s)
    rocks = tuple(sorted((r.t_s, r.passage, r.station_m) for r in faults.rockfalls))
    return FaultSchedule(robot, radio, rocks, faults.hard_landing_failure_prob)
