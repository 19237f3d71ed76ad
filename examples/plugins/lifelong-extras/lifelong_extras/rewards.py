"""The three rewards, built from the paper's primitives' parts (lifelong.rewards): progress ``f`` pays while the
task is satisfied and failure ``x`` costs. p6 uses the shared shape, where driving on while failing costs more;
p4 and p5 leave that extra cost out, because for them driving is how the failure is repaired (see each). All lie
within [-1, 0.25], the built-in rewards' range, so compounds average like ranges.
"""

from __future__ import annotations

import numpy as np

from lifelong import Readings, StatefulReward
from lifelong.rewards import FAILING, PROGRESS, progress, shaped

LIGHT_REACH = 1.0
"""Distance to the nearest light (metres) at which p4 fails completely; at the light it fails not at all."""


def seek_light(readings: Readings) -> np.ndarray:
    """p4: drive at a light. Pays progress made towards the nearest light (progress times the cosine of its
    true bearing, privileged; never negative) and fails in proportion to the distance to it. In [-0.25, 0.25].

    The approach pays at once, where the distance alone would pay only many steps later. Driving away costs
    nothing but the distance, so at the light a good seeker drives over it, turns back and crosses it again:
    it keeps practising the approach, which matters because robots are never reset while training."""
    facts = readings.facts
    if not facts.lights.shape[0]:
        return np.zeros(len(readings.state))
    distances = facts.light_distances()
    nearest = distances.argmin(axis=1)
    rows = np.arange(len(nearest))
    approach = np.maximum(progress(readings) * np.cos(facts.light_bearings()[rows, nearest]), 0.0)
    return PROGRESS * approach - FAILING * np.minimum(distances[rows, nearest] / LIGHT_REACH, 1.0)


class Explore(StatefulReward):
    """p5: keep moving away from where the robot has just been.

    It remembers each robot's last ``WINDOW`` positions (privileged) and fails in proportion to how close the
    robot is to their centroid: turning on the spot or circling fails, driving on through the arena does not.
    """

    WINDOW = 100
    """Positions remembered: 6.4 s, 82 cm of driving."""
    SPREAD = 0.2
    """Distance from the centroid (metres) at which exploring counts as fully satisfied."""

    def reset(self, mask: np.ndarray) -> None:
        if not hasattr(self, "trail") or len(self.trail) != len(mask):
            self.trail = np.zeros((len(mask), self.WINDOW, 2))
            self.total = np.zeros((len(mask), 2))
            self.count = np.zeros(len(mask), np.int64)
        self.trail[mask], self.total[mask], self.count[mask] = 0.0, 0.0, 0

    def __call__(self, readings: Readings) -> np.ndarray:
        here = readings.facts.pose[:, :2]
        rows, slot = np.arange(len(here)), self.count % self.WINDOW
        self.total += here - self.trail[rows, slot]  # a running sum over the window: O(robots) per step
        self.trail[rows, slot] = here
        self.count += 1
        centroid = self.total / np.minimum(self.count, self.WINDOW)[:, None]
        x = np.clip(1.0 - np.hypot(*(here - centroid).T) / self.SPREAD, 0.0, 1.0)
        # Driving is how exploring is repaired, so unlike avoidance it costs nothing extra while failing: with
        # the shared shape's Q, turning on the spot (which only fails) would beat driving out of a corner.
        return PROGRESS * progress(readings) - FAILING * x


WALL_SIDE = ("pR", "pRD")
"""The right-hand IR sensors: the wall p6 keeps to."""
SEARCHING = 0.2
"""Share of the progress reward paid while no wall is on the right, so a robot in open floor goes looking."""


def follow_wall(readings: Readings) -> np.ndarray:
    """p6: drive along a wall kept on the right (within IR range of pR or pRD), without running into anything
    ahead. Fails in proportion to the front sensors' strongest reading."""
    wall = np.maximum(*(readings.raw(name) for name in WALL_SIDE)) > 0.0
    front = np.maximum(readings.raw("pFR"), readings.raw("pFL")) / 2000.0
    f = progress(readings) * np.where(wall, 1.0, SEARCHING)
    return shaped(f, front)
