"""The e-puck's body, wheels and sensor layout, in SI units (metres, seconds, radians).

Dimensions follow the GCtronic e-puck as modelled in Webots; the control period is our choice: one discrete
action is held for ``CONTROL_PERIOD`` seconds, which makes a forward step 8.2 mm and an in-place turn 18 degrees,
fine enough to keep a 0.84 rad camera view on a moving target.
"""

from __future__ import annotations

import math

import numpy as np

BODY_RADIUS = 0.037
WHEEL_RADIUS = 0.0205
AXLE_LENGTH = 0.052
MAX_WHEEL_SPEED = 6.28
"""Top wheel speed in rad/s."""

CONTROL_PERIOD = 0.064
"""Seconds one action is held (Webots' usual e-puck time step)."""

MAX_SPEED = MAX_WHEEL_SPEED * WHEEL_RADIUS
"""Forward speed with both wheels at top speed, m/s."""
MAX_TURN_RATE = 2.0 * MAX_SPEED / AXLE_LENGTH
"""Angular speed turning in place with the wheels at +/- top speed, rad/s."""
MAX_STEP = MAX_SPEED * CONTROL_PERIOD
"""Largest forward displacement in one control period, metres."""

TURN_LEFT, FORWARD, TURN_RIGHT = 0, 1, 2
ACTION_NAMES = ("turn_left", "forward", "turn_right")
# (linear speed, angular speed) per action; positive angular speed turns left (counter-clockwise).
ACTION_VELOCITIES = np.array([[0.0, MAX_TURN_RATE], [MAX_SPEED, 0.0], [0.0, -MAX_TURN_RATE]])

IR_NAMES = ("pFR", "pRD", "pR", "pRR", "pRL", "pL", "pLD", "pFL")
IR_BEARINGS = np.array([-0.30, -0.80, -math.pi / 2, -2.64, 2.64, math.pi / 2, 0.80, 0.30])
"""Direction of each IR sensor relative to the heading (clockwise from front-right, as in the paper)."""
IR_RANGE = 0.06
IR_MAX_RAW = 2000.0
IR_THRESHOLD = 500.0

GROUND_NAMES = ("gL", "gC", "gR")
GROUND_OFFSETS = np.array([[0.030, 0.010], [0.030, 0.0], [0.030, -0.010]])
"""Ground-sensor positions in the robot frame (x forward, y left)."""
GROUND_BLACK_RAW = 900.0
GROUND_WHITE_RAW = 100.0
GROUND_THRESHOLD = 300.0

CAMERA_NAME = "c"
CAMERA_FOV = 0.84
CAMERA_WIDTH, CAMERA_HEIGHT = 52, 39
CAMERA_MIN_PIXELS = 5
"""A blue robot is recognised when it spans at least this many pixels of the 52-pixel-wide image."""

FEATURES = IR_NAMES + GROUND_NAMES + (CAMERA_NAME,)
"""The paper's binary state vector, in its canonical order."""

BLUE_SPEED_FACTOR = 0.5
"""The blue robot drives at this fraction of the e-puck's top speed, so a good follower can keep up."""
BLUE_PROBE = 0.03
"""The blue robot picks a new direction when an obstacle is this close ahead of its body."""


def camera_range(target_radius: float = BODY_RADIUS) -> float:
    """Farthest distance at which a robot of ``target_radius`` spans ``CAMERA_MIN_PIXELS`` pixels."""
    rad_per_pixel = CAMERA_FOV / CAMERA_WIDTH
    return 2.0 * target_radius / (CAMERA_MIN_PIXELS * rad_per_pixel)
