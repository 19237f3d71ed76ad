"""Scripted experts: the references p4-p6 are measured against. They cheat where it helps (p4 reads the light's
true bearing) and otherwise react to the same sensors a policy sees; each maps a world's readings to actions."""

from __future__ import annotations

import numpy as np

from lifelong import Readings

LEFT, FORWARD, RIGHT = 0, 1, 2
TURN_TOWARDS = np.radians(25.0)


def seek_light(readings: Readings) -> np.ndarray:
    """p4: turn towards the nearest light (true bearing), drive when it is within 25 degrees."""
    facts = readings.facts
    nearest = facts.light_distances().argmin(axis=1)
    rows = np.arange(len(nearest))
    bearing = facts.light_bearings()[rows, nearest]
    return np.where(np.abs(bearing) < TURN_TOWARDS, FORWARD, np.where(bearing > 0, LEFT, RIGHT))


def explore(readings: Readings) -> np.ndarray:
    """p5: drive straight; when the front IR sensors see something, turn away from the nearer side."""
    left = np.maximum(readings.raw("pFL"), readings.raw("pLD"))
    right = np.maximum(readings.raw("pFR"), readings.raw("pRD"))
    blocked = np.maximum(readings.raw("pFL"), readings.raw("pFR")) > 0
    return np.where(blocked, np.where(left > right, RIGHT, LEFT), FORWARD)


def follow_wall(readings: Readings) -> np.ndarray:
    """p6: a wall ahead: turn left; a wall on the right: drive on; none: turn right towards one, then drive."""
    ahead = np.maximum(readings.raw("pFR"), readings.raw("pFL")) > 500
    right = np.maximum(readings.raw("pR"), readings.raw("pRD")) > 500
    lost = (readings.raw("pR") == 0) & (readings.raw("pRD") == 0) & (readings.raw("pRR") > 0)
    return np.where(ahead, LEFT, np.where(right, FORWARD, np.where(lost, RIGHT, FORWARD)))


EXPERTS = {"p4": seek_light, "p5": explore, "p6": follow_wall}
