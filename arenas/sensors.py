"""Sensor models compiled with numba: the simulator's hot path.

These kernels read the poses that :mod:`lifelong.arenas.dynamics` produced and cast the e-puck's IR rays, sample its
ground sensors and decide what its camera recognises. ``tests/arenas/test_sensors.py`` holds them against
pymunk's ``segment_query_first`` on the same geometry (pymunk is the reference, not the engine).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from lifelong.arenas import epuck_body as robot
from lifelong.arenas.epuck_body import (
    BODY_RADIUS,
    CAMERA_FOV,
    GROUND_BLACK_RAW,
    GROUND_OFFSETS,
    GROUND_THRESHOLD,
    GROUND_WHITE_RAW,
    IR_BEARINGS,
    IR_MAX_RAW,
    IR_RANGE,
    IR_THRESHOLD,
    camera_range,
)
from numba import njit

from lifelong.numerics import portable_math as pm
from lifelong.numerics.kernel_cache import forget_if_changed

CAMERA_RANGE = camera_range()
NO_HIT = math.inf
CLEARANCE_REACH = 0.1
"""How far ahead :func:`blue_clearance` looks (m): the blue robot turns at ``BLUE_PROBE`` (0.03), so only
distances below it matter, and a short ray lets the cast skip every wall and obstacle out of its reach."""


@njit(cache=True, inline="always")
def _ray_segment(ox, oy, dx, dy, x0, y0, x1, y1):
    """Distance along the unit ray (o, d) to segment (x0,y0)-(x1,y1), inf when it misses."""
    ex, ey = x1 - x0, y1 - y0
    denom = dx * ey - dy * ex
    if denom == 0.0:
        return NO_HIT
    wx, wy = x0 - ox, y0 - oy
    t = (wx * ey - wy * ex) / denom
    u = (wx * dy - wy * dx) / denom
    if t < 0.0 or u < 0.0 or u > 1.0:
        return NO_HIT
    return t


@njit(cache=True, inline="always")
def _ray_disc(ox, oy, dx, dy, cx, cy, r):
    """Distance along the unit ray to the first crossing of a disc's boundary, inf when it misses."""
    fx, fy = ox - cx, oy - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0.0:
        return NO_HIT
    root = math.sqrt(disc)
    t = -b - root
    if t < 0.0:
        t = -b + root if c > 0.0 else 0.0  # origin inside the disc: touching
    return t if t >= 0.0 else NO_HIT


@njit(cache=True, inline="always")
def _box_beyond(px, py, cull, x0, y0, x1, y1):
    """True when the bounding box of segment (x0,y0)-(x1,y1) lies farther than ``cull`` from (px, py) along an
    axis: no point of the segment is within ``cull``, so a ray or reach that short cannot touch it. Callers
    pass their length plus a margin over rounding, so skipping never changes what they find."""
    return px - cull > max(x0, x1) or px + cull < min(x0, x1) or py - cull > max(y0, y1) or py + cull < min(y0, y1)


@njit(cache=True)
def cast_ray(ox, oy, dx, dy, max_t, segments, discs, bx, by, br):
    """Nearest hit along a ray against segments, disc obstacles and one extra disc (bx, by, br; br <= 0: none).
    Segments whose bounding box lies farther than ``max_t`` (and a margin over rounding) cannot be hit within
    it and are skipped."""
    best = max_t
    cull = max_t + 1e-9
    for k in range(segments.shape[0]):
        x0, y0, x1, y1 = segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3]
        if _box_beyond(ox, oy, cull, x0, y0, x1, y1):
            continue
        t = _ray_segment(ox, oy, dx, dy, x0, y0, x1, y1)
        if t < best:
            best = t
    for k in range(discs.shape[0]):
        t = _ray_disc(ox, oy, dx, dy, discs[k, 0], discs[k, 1], discs[k, 2])
        if t < best:
            best = t
    if br > 0.0:
        t = _ray_disc(ox, oy, dx, dy, bx, by, br)
        if t < best:
            best = t
    return best


@njit(cache=True, inline="always")
def _point_segment_distance(px, py, x0, y0, x1, y1):
    ex, ey = x1 - x0, y1 - y0
    length2 = ex * ex + ey * ey
    u = 0.0 if length2 == 0.0 else min(max(((px - x0) * ex + (py - y0) * ey) / length2, 0.0), 1.0)
    return pm.hypot(px - (x0 + u * ex), py - (y0 + u * ey))


@njit(cache=True)
def _cast_ray_near(ox, oy, dx, dy, max_t, segments, seg_idx, n_seg, discs, disc_idx, n_disc):
    """:func:`cast_ray` over the pre-selected nearby segments and discs only."""
    best = max_t
    for j in range(n_seg):
        k = seg_idx[j]
        t = _ray_segment(ox, oy, dx, dy, segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3])
        if t < best:
            best = t
    for j in range(n_disc):
        k = disc_idx[j]
        t = _ray_disc(ox, oy, dx, dy, discs[k, 0], discs[k, 1], discs[k, 2])
        if t < best:
            best = t
    return best


@njit(cache=True)
def _on_black(x, y, black_boxes, black_discs):
    for k in range(black_boxes.shape[0]):
        if black_boxes[k, 0] <= x <= black_boxes[k, 2] and black_boxes[k, 1] <= y <= black_boxes[k, 3]:
            return True
    for k in range(black_discs.shape[0]):
        dx, dy, r = x - black_discs[k, 0], y - black_discs[k, 1], black_discs[k, 2]
        if dx * dx + dy * dy <= r * r:  # products, not ** 2: numba's ** calls the C library's pow
            return True
    return False


@njit(cache=True)
def sense(poses, blue, segments, discs, obstacle_segments, black_boxes, black_discs,
          ir_raw, ground_raw, camera_count, state):
    """Fill the paper's raw sensor arrays and its 12 state bits (columns 0-11 of ``state``) for every robot.

    Args:
        poses: (N, 3) x, y, heading of each e-puck.
        blue: (N, K, 2) positions of each robot's own K blue robots (K may be 0).
        ir_raw, ground_raw, camera_count, state: outputs, (N, 8), (N, 3), (N,), (N, >= 12) binary.
    """
    reach = BODY_RADIUS + IR_RANGE
    cull = reach + 1e-9
    n_blue = blue.shape[1]
    seg_idx = np.empty(segments.shape[0], np.int64)
    disc_idx = np.empty(discs.shape[0] + n_blue, np.int64)
    local_discs = np.empty((discs.shape[0] + n_blue, 3))
    local_discs[: discs.shape[0]] = discs
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        # Only shapes within IR reach can be hit: select them once, then cast the 8 rays against those.
        n_seg = 0
        for k in range(segments.shape[0]):
            x0, y0, x1, y1 = segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3]
            if _box_beyond(x, y, cull, x0, y0, x1, y1):  # the exact test below still decides
                continue
            if _point_segment_distance(x, y, x0, y0, x1, y1) < reach:
                seg_idx[n_seg] = k
                n_seg += 1
        n_disc = 0
        for k in range(discs.shape[0]):
            if pm.hypot(x - discs[k, 0], y - discs[k, 1]) < reach + discs[k, 2]:
                disc_idx[n_disc] = k
                n_disc += 1
        for k in range(n_blue):
            bx, by = blue[i, k, 0], blue[i, k, 1]
            if pm.hypot(x - bx, y - by) < reach + BODY_RADIUS:
                j = discs.shape[0] + k
                local_discs[j, 0], local_discs[j, 1], local_discs[j, 2] = bx, by, BODY_RADIUS
                disc_idx[n_disc] = j
                n_disc += 1
        # IR: rays leave the centre radially, so distance past the body surface is t - radius.
        for s in range(IR_BEARINGS.shape[0]):
            a = th + IR_BEARINGS[s]
            t = _cast_ray_near(x, y, pm.cos(a), pm.sin(a), reach, segments, seg_idx, n_seg, local_discs,
                               disc_idx, n_disc)
            d = max(t - BODY_RADIUS, 0.0)
            ir_raw[i, s] = IR_MAX_RAW * (1.0 - d / IR_RANGE) if d < IR_RANGE else 0.0
            state[i, s] = ir_raw[i, s] > IR_THRESHOLD
        c, sn = pm.cos(th), pm.sin(th)
        for g in range(GROUND_OFFSETS.shape[0]):
            gx = x + c * GROUND_OFFSETS[g, 0] - sn * GROUND_OFFSETS[g, 1]
            gy = y + sn * GROUND_OFFSETS[g, 0] + c * GROUND_OFFSETS[g, 1]
            ground_raw[i, g] = GROUND_BLACK_RAW if _on_black(gx, gy, black_boxes, black_discs) else GROUND_WHITE_RAW
            state[i, 8 + g] = ground_raw[i, g] > GROUND_THRESHOLD
        count = 0
        for k in range(n_blue):
            count += _sees(x + c * BODY_RADIUS, y + sn * BODY_RADIUS, th, blue[i, k, 0], blue[i, k, 1],
                           obstacle_segments, discs)
        camera_count[i] = count
        state[i, 11] = count > 0


@njit(cache=True)
def _sees(cx, cy, th, bx, by, obstacle_segments, discs):
    """1 when the blue robot at (bx, by) is in the camera's view, large enough and not hidden by an obstacle."""
    vx, vy = bx - cx, by - cy
    dist = pm.hypot(vx, vy)
    if dist > CAMERA_RANGE or dist < 1e-9:
        return 0
    bearing = pm.atan2(vy, vx) - th
    bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
    half_width = pm.asin(min(1.0, BODY_RADIUS / dist))
    if abs(bearing) - half_width > CAMERA_FOV / 2.0:
        return 0
    ux, uy = vx / dist, vy / dist
    if cast_ray(cx, cy, ux, uy, dist, obstacle_segments, discs, 0.0, 0.0, 0.0) < dist:
        return 0
    return 1


@njit(cache=True)
def blue_clearance(blue, headings, poses, segments, discs, radius, out):
    """Free distance ahead of each blue robot's body (a disc of ``radius``, as its robot) along its heading, at
    most ``CLEARANCE_REACH`` scaled by the body (its own robot counts as an obstacle); ``blue``, ``headings``
    and ``out`` are (N, K, ...) per robot and blue robot."""
    reach = radius + CLEARANCE_REACH * (radius / BODY_RADIUS)
    for i in range(blue.shape[0]):
        for k in range(blue.shape[1]):
            t = cast_ray(blue[i, k, 0], blue[i, k, 1], pm.cos(headings[i, k]), pm.sin(headings[i, k]), reach,
                         segments, discs, poses[i, 0], poses[i, 1], radius)
            out[i, k] = t - radius


@njit(cache=True)
def ray_distances(poses, bearings, reach, segments, discs, out):
    """``out[i, b]``: free distance from robot i's body surface along bearing ``bearings[b]`` (radians from its
    heading, left positive) to the nearest wall or obstacle, at most ``reach``."""
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        for b in range(bearings.shape[0]):
            a = th + bearings[b]
            dx, dy = pm.cos(a), pm.sin(a)
            out[i, b] = cast_ray(x + BODY_RADIUS * dx, y + BODY_RADIUS * dy, dx, dy, reach, segments, discs,
                                 0.0, 0.0, 0.0)


LIGHT_FALLOFF = 0.5
"""Distance (m) at which a light of intensity 1 reads 0.5: ``intensity / (1 + (d / LIGHT_FALLOFF)^2)``."""
LIGHT_SECTOR = math.radians(30.0)
"""Half-width of the light sensor's front sector; left and right sectors cover the rest of each side."""


@njit(cache=True)
def sense_light(poses, lights, obstacle_segments, discs, out):
    """The light sensor: ``out`` (N, 3) gets the brightest light seen in the left, front and right sectors.

    A light counts when nothing lies on the line from the robot's centre to it (obstacles; walls cannot be in
    the way inside the arena, blue robots are too low to shade it).
    """
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        out[i, 0] = out[i, 1] = out[i, 2] = 0.0
        for k in range(lights.shape[0]):
            vx, vy = lights[k, 0] - x, lights[k, 1] - y
            d = pm.hypot(vx, vy)
            if d > 1e-9 and cast_ray(x, y, vx / d, vy / d, d, obstacle_segments, discs, 0.0, 0.0, 0.0) < d:
                continue
            q = d / LIGHT_FALLOFF
            level = lights[k, 2] / (1.0 + q * q)
            bearing = (pm.atan2(vy, vx) - th + math.pi) % (2.0 * math.pi) - math.pi if d > 1e-9 else 0.0
            sector = 1 if abs(bearing) <= LIGHT_SECTOR else (0 if bearing > 0.0 else 2)
            if level > out[i, sector]:
                out[i, sector] = level


forget_if_changed(sys.modules[__name__], robot, pm)  # kernels compile robot.py's constants and pm in
