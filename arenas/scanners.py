"""Sensor kernels of robots other than the e-puck, compiled with numba: lidar, camera bins, reflectance.

The lidar is the costly one (360 beams per robot per step). A beam's range is its nearest hit among walls,
obstacle edges, disc obstacles and the robot's blue robots, exactly as a brute-force cast against every shape
(``tests/arenas/test_scanners.py`` holds the two to 1e-9). It gets there in far fewer casts: the walls are a
rectangle, which a beam leaves through the nearer of two slabs; any other shape can only be hit by the beams
inside the angle it subtends, so it is cast against those beams alone (with one beam of margin each side), a
shape beyond the maximum range is skipped, and an obstacle edge seen from behind is skipped too (a ray reaches
it only through the box's front face, which is hit no farther away).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from lifelong.arenas import sensors
from lifelong.arenas.sensors import _on_black, _ray_disc, _ray_segment, cast_ray
from numba import njit

from lifelong.numerics import portable_math as pm
from lifelong.numerics.kernel_cache import forget_if_changed

TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _beam_index(angle, beams):
    """The fractional beam index of a direction (radians from the heading, left positive), in [0, beams)."""
    f = angle * (beams / TWO_PI)
    f = f - math.floor(f / beams) * beams
    return f


@njit(cache=True, inline="always")
def _cast_segment_beams(out, i, x, y, dxs, dys, first, count, x0, y0, x1, y1):
    beams = dxs.shape[0]
    b = first
    for _ in range(count):
        t = _ray_segment(x, y, dxs[b], dys[b], x0, y0, x1, y1)
        if t < out[i, b]:
            out[i, b] = t
        b += 1
        if b == beams:  # cheaper than a modulo per beam
            b = 0


@njit(cache=True, inline="always")
def _cast_disc_beams(out, i, x, y, dxs, dys, first, count, cx, cy, r):
    beams = dxs.shape[0]
    b = first
    for _ in range(count):
        t = _ray_disc(x, y, dxs[b], dys[b], cx, cy, r)
        if t < out[i, b]:
            out[i, b] = t
        b += 1
        if b == beams:
            b = 0


@njit(cache=True, inline="always")
def _segment_span(x, y, th, beams, x0, y0, x1, y1):
    """(first beam, beam count) that can meet segment (x0,y0)-(x1,y1) from (x, y): the shorter arc between its
    endpoints' directions, one beam wider each side. A segment through the origin spans every beam."""
    cross = (x0 - x) * (y1 - y) - (y0 - y) * (x1 - x)
    if abs(cross) < 1e-12:
        return 0, beams
    f0 = _beam_index(pm.atan2(y0 - y, x0 - x) - th, beams)
    f1 = _beam_index(pm.atan2(y1 - y, x1 - x) - th, beams)
    lo, hi = (f0, f1) if cross > 0.0 else (f1, f0)  # counter-clockwise from lo to hi
    width = hi - lo
    if width < 0.0:
        width += beams
    first = int(math.floor(lo)) - 1
    count = min(int(math.ceil(width)) + 3, beams)
    return first % beams, count


@njit(cache=True, error_model="numpy")
def lidar_scan(poses, cb, sb, max_range, width, height, edges, discs, blue, blue_radius, out, ring=True):
    """``out[i, b]``: range of robot i's beam b from its centre to the nearest hit, at most ``max_range``.
    ``ring``: the beams are evenly spaced all around (a lidar), so an edge or disc is cast only against the
    beams that can meet it; otherwise (a sensor with a field of view) against every beam.

    Args:
        cb, sb: (B,) cosine and sine of each beam's direction in the robot frame (beam 0 ahead).
        width, height: the walls, the rectangle from (0, 0): a beam leaves it where it crosses the nearer of its
            two slabs, so the walls cost two divisions a beam and no search.
        edges: (S, 4) box obstacle edges, counter-clockwise (seen from outside).
        discs: (D, 3) disc obstacles; ``blue`` (N, K, 2) each robot's blue robots, discs of ``blue_radius``.
    """
    beams = cb.shape[0]
    cull = max_range + 1e-9
    dxs, dys = np.empty(beams), np.empty(beams)
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        c, s = pm.cos(th), pm.sin(th)
        for b in range(beams):  # the beams' world directions, and where each leaves the walls (x/0 is +-inf)
            dx, dy = c * cb[b] - s * sb[b], s * cb[b] + c * sb[b]
            dxs[b], dys[b] = dx, dy
            wall = min(max(-x / dx, (width - x) / dx), max(-y / dy, (height - y) / dy))
            out[i, b] = min(wall, max_range)
        for k in range(edges.shape[0]):
            x0, y0, x1, y1 = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
            if (x - cull > max(x0, x1) or x + cull < min(x0, x1) or y - cull > max(y0, y1)
                    or y + cull < min(y0, y1)):
                continue
            if (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0) > 0.0:
                continue  # the inside of a box edge: its front face is nearer along any beam through it
            first, count = _segment_span(x, y, th, beams, x0, y0, x1, y1) if ring else (0, beams)
            _cast_segment_beams(out, i, x, y, dxs, dys, first, count, x0, y0, x1, y1)
        for k in range(discs.shape[0] + blue.shape[1]):
            if k < discs.shape[0]:
                cx, cy, r = discs[k, 0], discs[k, 1], discs[k, 2]
            else:
                cx, cy, r = blue[i, k - discs.shape[0], 0], blue[i, k - discs.shape[0], 1], blue_radius
            d = pm.hypot(cx - x, cy - y)
            if d - r > cull:
                continue
            if d <= r or not ring:
                first, count = 0, beams
            else:
                centre = _beam_index(pm.atan2(cy - y, cx - x) - th, beams)
                half = pm.asin(r / d) * (beams / TWO_PI)
                first = int(math.floor(centre - half)) - 1
                count = min(int(math.ceil(2.0 * half)) + 3, beams)
                first = first % beams
            _cast_disc_beams(out, i, x, y, dxs, dys, first, count, cx, cy, r)


@njit(cache=True)
def lidar_sectors(ranges, sectors, min_range, max_range, out, offset):
    """``out[i, offset + k]``: sector k's nearest beam, normalized to [0, 1] over [min_range, max_range].
    Sector k is centred on beam ``k * per`` (``per`` = beams / sectors) and holds the beams within half a sector
    of it."""
    beams = ranges.shape[1]
    per = beams // sectors
    start = -(per // 2)
    span = max_range - min_range
    for i in range(ranges.shape[0]):
        b = start % beams  # sector 0 starts half a sector right of ahead, so it wraps round beam 0
        for k in range(sectors):
            best = max_range
            for _ in range(per):
                if ranges[i, b] < best:
                    best = ranges[i, b]
                b += 1
                if b == beams:
                    b = 0
            out[i, offset + k] = min(max((best - min_range) / span, 0.0), 1.0)


@njit(cache=True)
def camera_bins(poses, blue, body_radius, fov, visible_range, obstacle_segments, discs, out, offset, bins):
    """``out[i, offset + k]``: the share of camera bin k (left to right) that robot i's blue robots cover, each
    seen as the angle its body subtends from the camera at the front of the robot, when it is in the field of
    view, within ``visible_range`` and not hidden behind an obstacle (line of sight to its centre)."""
    width = fov / bins
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        cx, cy = x + pm.cos(th) * body_radius, y + pm.sin(th) * body_radius
        for k in range(bins):
            out[i, offset + k] = 0.0
        for m in range(blue.shape[1]):
            vx, vy = blue[i, m, 0] - cx, blue[i, m, 1] - cy
            dist = pm.hypot(vx, vy)
            if dist > visible_range or dist < 1e-9:
                continue
            bearing = (pm.atan2(vy, vx) - th + math.pi) % TWO_PI - math.pi
            half = pm.asin(min(1.0, body_radius / dist))
            if abs(bearing) - half > fov / 2.0:
                continue
            if cast_ray(cx, cy, vx / dist, vy / dist, dist, obstacle_segments, discs, 0.0, 0.0, 0.0) < dist:
                continue
            left, right = bearing + half, bearing - half  # bins run from +fov/2 (bin 0) to -fov/2
            for k in range(bins):
                top = fov / 2.0 - k * width
                overlap = min(left, top) - max(right, top - width)
                if overlap > 0.0:
                    out[i, offset + k] = min(out[i, offset + k] + overlap / width, 1.0)


@njit(cache=True)
def drive_limits(actions, limits, half_axle, wheel_limit, velocity, taken):
    """Continuous commands in [-1, 1]^2 (clipped) as (m/s, rad/s) within ``limits``, each wheel then clipped to
    +/- ``wheel_limit`` m/s; ``taken`` gets the driven velocity as fractions of the limits."""
    for i in range(actions.shape[0]):
        v = min(max(actions[i, 0], -1.0), 1.0) * limits[0]
        w = min(max(actions[i, 1], -1.0), 1.0) * limits[1]
        left = min(max(v - w * half_axle, -wheel_limit), wheel_limit)
        right = min(max(v + w * half_axle, -wheel_limit), wheel_limit)
        velocity[i, 0] = (left + right) / 2.0
        velocity[i, 1] = (right - left) / (2.0 * half_axle)
        taken[i, 0] = velocity[i, 0] / limits[0]
        taken[i, 1] = velocity[i, 1] / limits[1]


@njit(cache=True)
def reflectance(poses, offsets, black_boxes, black_discs, out, offset):
    """``out[i, offset + g]``: 1.0 where downward sensor g of robot i is over black floor, else 0.0."""
    for i in range(poses.shape[0]):
        x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
        c, s = pm.cos(th), pm.sin(th)
        for g in range(offsets.shape[0]):
            gx = x + c * offsets[g, 0] - s * offsets[g, 1]
            gy = y + s * offsets[g, 0] + c * offsets[g, 1]
            out[i, offset + g] = 1.0 if _on_black(gx, gy, black_boxes, black_discs) else 0.0


def beam_directions(lidar) -> tuple[np.ndarray, np.ndarray]:
    """Cosine and sine of each of a range sensor's beam directions (:meth:`Lidar.angles`)."""
    angles = lidar.angles()
    return pm.cos_array(angles), pm.sin_array(angles)


forget_if_changed(sys.modules[__name__], sensors, pm)  # kernels compile the sensors' kernels and pm in
