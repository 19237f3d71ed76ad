"""The built-in primitives' rewards: pure, batched functions of the world's readings, all in [-1, 0.25].

All three share one shape, so their ranges match (the paper assumes equal ranges). Progress ``f`` is the real
forward displacement as a fraction of a full step (0 when pushing a wall, never negative); ``x`` in [0, 1] is
how badly the task is failing right now:

    r = P * f * (1 - x)  -  x * (B + Q * f)        P = 0.25, B = 0.25, Q = 0.75

Failing costs ``B`` whatever the robot does, and driving on while failing costs ``Q`` more. ``Q`` is three times
``P`` on purpose: in an AND of n <= 3 tasks (the mean of their rewards) the other tasks' progress pays at most
``(n - 1) * P / n`` for driving on, so driving on while one constituent fails always scores below turning away.
With the paper's symmetric shape (progress minus failure) a compound learner drove straight across black
floor, since p1's progress reward paid for it; see docs/tasks.md.
"""

from __future__ import annotations

import numpy as np

from arenas import Readings
from arenas.robot import IR_MAX_RAW, MAX_STEP

PROGRESS = 0.25
"""P: reward for a full forward step while the task is satisfied."""
FAILING = 0.25
"""B: cost per step of failing, whatever the action."""
FAILING_FORWARD = 0.75
"""Q: extra cost of a full forward step while failing."""


def progress(readings: Readings) -> np.ndarray:
    """Forward displacement this step as a fraction of a full forward step, in [0, 1]."""
    return np.minimum(np.maximum(readings.forward * (1.0 / MAX_STEP), 0.0), 1.0)  # np.clip costs 4x more


def shaped(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The shared reward shape, from progress ``f`` and failure ``x`` (both in [0, 1])."""
    return f * (PROGRESS - (PROGRESS + FAILING_FORWARD) * x) - FAILING * x  # = P f (1 - x) - x (B + Q f)


def obstacle_failure(readings: Readings) -> np.ndarray:
    """p1's x: the strongest IR reading / 2000."""
    return readings.ir_raw.max(axis=1) / IR_MAX_RAW


def lost_failure(readings: Readings) -> np.ndarray:
    """p2's x: 1 while the camera does not recognise the blue robot, else 0."""
    return (readings.camera_count == 0).astype(np.float64)


def black_failure(readings: Readings) -> np.ndarray:
    """p3's x: the share of ground sensors on black."""
    return readings.state[:, 8:11].mean(axis=1)


def avoid_obstacles(readings: Readings) -> np.ndarray:
    """p1: drive, keeping every IR sensor quiet."""
    return shaped(progress(readings), obstacle_failure(readings))


def follow_blue(readings: Readings) -> np.ndarray:
    """p2: drive after the blue robot while the camera recognises it."""
    return shaped(progress(readings), lost_failure(readings))


def avoid_black(readings: Readings) -> np.ndarray:
    """p3: drive, keeping the ground sensors off black."""
    return shaped(progress(readings), black_failure(readings))
