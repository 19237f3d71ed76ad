"""The paper's three rewards as one numba loop each (:mod:`lifelong.rewards` calls them, loading this module at
a reward's first call): they are on the hot path of every training and test step. Each does its numpy helper's
arithmetic in the helper's order, so it returns the same numbers bit for bit (tests/lifelong/test_rewards.py)."""

from __future__ import annotations

import sys

from numba import njit

from lifelong.arenas import epuck_body as robot
from lifelong.arenas.epuck_body import GROUND_THRESHOLD, IR_MAX_RAW, MAX_STEP
from lifelong.numerics.kernel_cache import forget_if_changed
from lifelong.rewards.shape import FAILING, FAILING_FORWARD, PROGRESS


@njit(cache=True, inline="always")
def _shaped_one(forward, x):
    """:func:`shaped` of :func:`progress` for one robot, in their order of operations."""
    f = min(max(forward * (1.0 / MAX_STEP), 0.0), 1.0)
    return f * (PROGRESS - (PROGRESS + FAILING_FORWARD) * x) - FAILING * x


@njit(cache=True)
def obstacle_loop(forward, ir_raw, out):
    for i in range(out.shape[0]):
        x = ir_raw[i, 0]
        for s in range(1, ir_raw.shape[1]):
            x = max(x, ir_raw[i, s])
        out[i] = _shaped_one(forward[i], x / IR_MAX_RAW)


@njit(cache=True)
def lost_loop(forward, camera_count, out):
    for i in range(out.shape[0]):
        out[i] = _shaped_one(forward[i], 1.0 if camera_count[i] == 0 else 0.0)


@njit(cache=True)
def black_loop(forward, ground_raw, out):
    for i in range(out.shape[0]):
        on = 0.0
        for g in range(ground_raw.shape[1]):
            if ground_raw[i, g] > GROUND_THRESHOLD:
                on += 1.0
        out[i] = _shaped_one(forward[i], on / ground_raw.shape[1])


forget_if_changed(sys.modules[__name__], robot)  # the loops compile MAX_STEP and the thresholds in (robot file)
