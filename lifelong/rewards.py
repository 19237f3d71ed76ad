"""The built-in primitives' rewards: pure, batched functions of the world's readings, each in [-1, 1].

All three share one shape so their ranges match (the paper assumes equal ranges): progress ``f`` is the real
forward displacement as a fraction of a full step (0 when pushing a wall, never negative), and a task's
"failure" signal ``x`` in [0, 1] both blocks the progress reward and costs up to 1:

    r = f * (1 - x) - x

See docs/tasks.md for each formula and why.
"""

from __future__ import annotations

import numpy as np

from arenas import Readings
from arenas.robot import IR_MAX_RAW, MAX_STEP


def progress(readings: Readings) -> np.ndarray:
    """Forward displacement this step as a fraction of a full forward step, in [0, 1]."""
    return np.clip(readings.forward / MAX_STEP, 0.0, 1.0)


def avoid_obstacles(readings: Readings) -> np.ndarray:
    """p1: drive, and keep every IR sensor quiet (x = strongest IR reading / 2000)."""
    x = readings.ir_raw.max(axis=1) / IR_MAX_RAW
    return progress(readings) * (1.0 - x) - x


def avoid_black(readings: Readings) -> np.ndarray:
    """p3: drive, and keep the ground sensors off black (x = share of ground sensors on black)."""
    x = readings.state[:, 8:11].mean(axis=1)
    return progress(readings) * (1.0 - x) - x


def follow_blue(readings: Readings) -> np.ndarray:
    """p2: keep the blue robot recognised by the camera, driving after it.

    Seen: 0.5 + 0.5 f (1 for a full step towards it); not seen: -0.5.
    """
    seen = (readings.camera_count > 0).astype(np.float64)
    return seen * (0.5 + 0.5 * progress(readings)) - (1.0 - seen) * 0.5
