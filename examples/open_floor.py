"""A reward of your own, in a module of its own: importing it registers it, so scripts can use it, and so can the
CLI (``PYTHONPATH=examples lifelong --plugin open_floor train p4``). A reward defined in the script being run
is refused: its reference (``__main__:...``) would resolve in no other process."""

from __future__ import annotations

import numpy as np
from lifelong.arenas import Readings

import lifelong


def seek_open_floor(readings: Readings) -> np.ndarray:
    """p4: keep moving while nothing is within IR range at the sides (a wall-shy explorer), in [-1, 1]."""
    sides = readings.ir_raw[:, [2, 5]].max(axis=1) / 2000.0
    moving = np.clip(readings.forward / 0.0082, 0.0, 1.0)
    return moving * (1.0 - sides) - sides


lifelong.register_reward(seek_open_floor)
