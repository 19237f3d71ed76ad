"""Rigid-body motion of the e-pucks and blue robots, compiled with numba.

Each robot is a frictionless disc driven at a set velocity; after each move it is pushed out of walls, obstacles
and its own blue robots (equal masses share the push). This is the contact model pymunk applies to the same
geometry (``tests/arenas/test_dynamics.py`` holds the two against each other), written per robot so that a
robot's motion depends on nothing but its own state: bit-for-bit reproducible, and identical whether the robot is
stepped alone or in a batch. ``docs/architecture.md`` says why we departed from stepping pymunk itself.
"""

from __future__ import annotations

import math
import sys

from lifelong.arenas import epuck_body as robot
from lifelong.arenas.epuck_body import ACTION_VELOCITIES, BODY_RADIUS
from numba import njit

from lifelong.numerics import portable_math as pm
from lifelong.numerics.kernel_cache import forget_if_changed

_CONTACT_PASSES = 3
"""Push-out passes per step: enough for a disc wedged between a wall and an obstacle to settle."""


@njit(cache=True, inline="always")
def _push_out_box(x, y, r, x0, y0, x1, y1):
    """The disc centre moved out of the box grown by r (unchanged when not touching)."""
    cx, cy = min(max(x, x0), x1), min(max(y, y0), y1)
    dx, dy = x - cx, y - cy
    d2 = dx * dx + dy * dy
    if d2 >= r * r:
        return x, y
    if d2 > 0.0:
        d = math.sqrt(d2)
        return cx + dx / d * r, cy + dy / d * r
    # centre inside the box: leave through the nearest side
    left, right, bottom, top = x - x0, x1 - x, y - y0, y1 - y
    m = min(left, right, bottom, top)
    if m == left:
        return x0 - r, y
    if m == right:
        return x1 + r, y
    if m == bottom:
        return x, y0 - r
    return x, y1 + r


@njit(cache=True, inline="always")
def _push_out_disc(x, y, r, cx, cy, cr):
    dx, dy = x - cx, y - cy
    d = pm.hypot(dx, dy)
    reach = r + cr
    if d >= reach:
        return x, y
    if d == 0.0:
        return cx + reach, cy
    return cx + dx / d * reach, cy + dy / d * reach


@njit(cache=True)
def _resolve_static(x, y, r, width, height, boxes, discs):
    """Up to ``_CONTACT_PASSES`` push-out passes of a disc of radius ``r``. A pass that moves nothing is a fixed
    point: the passes left would repeat it exactly, so they are skipped (most steps touch nothing, and take one
    pass)."""
    for _ in range(_CONTACT_PASSES):
        start_x, start_y = x, y
        x = min(max(x, r), width - r)
        y = min(max(y, r), height - r)
        for k in range(boxes.shape[0]):
            x, y = _push_out_box(x, y, r, boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3])
        for k in range(discs.shape[0]):
            x, y = _push_out_disc(x, y, r, discs[k, 0], discs[k, 1], discs[k, 2])
        if x == start_x and y == start_y:
            break
    return x, y


@njit(cache=True, inline="always")
def _move(i, lin, ang, poses, blue, blue_heading, blue_speed, dt, width, height, boxes, discs, r, forward):
    """Robot ``i`` (a disc of radius ``r``, as are its blue robots) driven at (``lin``, ``ang``) for ``dt``."""
    two_r = 2.0 * r
    x0, y0, th = poses[i, 0], poses[i, 1], poses[i, 2]
    c, s = pm.cos(th), pm.sin(th)
    x, y = _resolve_static(x0 + lin * c * dt, y0 + lin * s * dt, r, width, height, boxes, discs)
    for k in range(blue.shape[1]):
        bx = blue[i, k, 0] + blue_speed[k] * pm.cos(blue_heading[i, k]) * dt
        by = blue[i, k, 1] + blue_speed[k] * pm.sin(blue_heading[i, k]) * dt
        bx, by = _resolve_static(bx, by, r, width, height, boxes, discs)
        dx, dy = x - bx, y - by
        d = pm.hypot(dx, dy)
        if 0.0 < d < two_r:
            half = (two_r - d) / 2.0
            x, y = x + dx / d * half, y + dy / d * half
            bx, by = bx - dx / d * half, by - dy / d * half
            x, y = _resolve_static(x, y, r, width, height, boxes, discs)
            bx, by = _resolve_static(bx, by, r, width, height, boxes, discs)
        blue[i, k, 0], blue[i, k, 1] = bx, by
    for k in range(blue.shape[1]):  # blue robots push each other apart as they push the robot
        for m in range(k):
            dx, dy = blue[i, k, 0] - blue[i, m, 0], blue[i, k, 1] - blue[i, m, 1]
            d = pm.hypot(dx, dy)
            if 0.0 < d < two_r:
                half = (two_r - d) / 2.0
                kx, ky = _resolve_static(blue[i, k, 0] + dx / d * half, blue[i, k, 1] + dy / d * half, r,
                                         width, height, boxes, discs)
                mx, my = _resolve_static(blue[i, m, 0] - dx / d * half, blue[i, m, 1] - dy / d * half, r,
                                         width, height, boxes, discs)
                blue[i, k, 0], blue[i, k, 1], blue[i, m, 0], blue[i, m, 1] = kx, ky, mx, my
    poses[i, 0], poses[i, 1] = x, y
    poses[i, 2] = pm.atan2(pm.sin(th + ang * dt), pm.cos(th + ang * dt))
    forward[i] = (x - x0) * c + (y - y0) * s


@njit(cache=True)
def step_bodies(actions, poses, blue, blue_heading, blue_speed, dt, width, height, boxes, discs, forward):
    """Advance every e-puck (and its blue robots) by ``dt`` in place; ``forward`` gets the real displacement
    along each e-puck's previous heading.

    Args:
        blue: (N, K, 2) positions of each robot's K blue robots (K may be 0); ``blue_heading`` (N, K);
            ``blue_speed`` (K,) m/s.
    """
    for i in range(poses.shape[0]):
        _move(i, ACTION_VELOCITIES[actions[i], 0], ACTION_VELOCITIES[actions[i], 1], poses, blue, blue_heading,
              blue_speed, dt, width, height, boxes, discs, BODY_RADIUS, forward)


@njit(cache=True)
def step_velocities(velocities, poses, blue, blue_heading, blue_speed, dt, width, height, boxes, discs, radius,
                    forward):
    """:func:`step_bodies` for any disc robot: robot ``i`` drives at ``velocities[i]`` = (m/s, rad/s)."""
    for i in range(poses.shape[0]):
        _move(i, velocities[i, 0], velocities[i, 1], poses, blue, blue_heading, blue_speed, dt, width, height,
              boxes, discs, radius, forward)


forget_if_changed(sys.modules[__name__], robot, pm)  # kernels compile robot.py's constants and pm in
