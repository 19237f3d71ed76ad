"""The e-puck's body, wheels and sensor layout, in SI units (metres, seconds, radians), read from its robot file
``arenas/data/robots/e-puck.toml`` (the numba kernels compile these constants in; a changed file recompiles them).

Dimensions follow the GCtronic e-puck as modelled in Webots; the control period is our choice: one discrete
action is held for ``CONTROL_PERIOD`` seconds, which makes a forward step 8.2 mm and an in-place turn 18 degrees,
fine enough to keep a 0.84 rad camera view on a moving target.
"""

from __future__ import annotations

import numpy as np
from lifelong.arenas.robot_files import EPUCK, builtin_robot_file, load_robot

SPEC = load_robot(EPUCK)
SOURCE = builtin_robot_file(EPUCK)
"""The file the constants below come from."""
_IR, _GROUND, _CAMERA = SPEC.sensor("ir"), SPEC.sensor("ground"), SPEC.sensor("camera")

BODY_RADIUS = SPEC.body.radius
WHEEL_RADIUS = SPEC.body.wheel_radius
AXLE_LENGTH = SPEC.body.axle_length
MAX_WHEEL_SPEED = SPEC.drive.max_wheel_speed
"""Top wheel speed in rad/s."""

CONTROL_PERIOD = SPEC.drive.control_period
"""Seconds one action is held (Webots' usual e-puck time step)."""

MAX_SPEED = MAX_WHEEL_SPEED * WHEEL_RADIUS
"""Forward speed with both wheels at top speed, m/s."""
MAX_TURN_RATE = 2.0 * MAX_SPEED / AXLE_LENGTH
"""Angular speed turning in place with the wheels at +/- top speed, rad/s."""
MAX_STEP = MAX_SPEED * CONTROL_PERIOD
"""Largest forward displacement in one control period, metres."""

TURN_LEFT, FORWARD, TURN_RIGHT = 0, 1, 2
ACTION_NAMES = SPEC.actions.names
# (linear speed, angular speed) per action; positive angular speed turns left (counter-clockwise).
ACTION_VELOCITIES = np.array([[s * MAX_SPEED, t * MAX_TURN_RATE]
                              for s, t in zip(SPEC.actions.speed, SPEC.actions.turn)])

IR_NAMES = _IR.names
IR_BEARINGS = np.array(_IR.bearings)
"""Direction of each IR sensor relative to the heading (clockwise from front-right, as in the paper)."""
IR_RANGE = _IR.range
IR_MAX_RAW = _IR.max_raw
IR_THRESHOLD = _IR.threshold

GROUND_NAMES = _GROUND.names
GROUND_OFFSETS = np.array(_GROUND.offsets)
"""Ground-sensor positions in the robot frame (x forward, y left)."""
GROUND_BLACK_RAW = _GROUND.black_raw
GROUND_WHITE_RAW = _GROUND.white_raw
GROUND_THRESHOLD = _GROUND.threshold

CAMERA_NAME = _CAMERA.names[0]
CAMERA_FOV = _CAMERA.fov
CAMERA_WIDTH, CAMERA_HEIGHT = _CAMERA.width, _CAMERA.height
CAMERA_MIN_PIXELS = _CAMERA.min_pixels
"""A blue robot is recognised when it spans at least this many pixels of the 52-pixel-wide image."""

FEATURES = IR_NAMES + GROUND_NAMES + (CAMERA_NAME,)
"""The paper's binary state vector, in its canonical order."""

BLUE_SPEED_FACTOR = SPEC.blue_robot.speed_factor
"""The blue robot drives at this fraction of the e-puck's top speed, so a good follower can keep up."""
BLUE_PROBE = SPEC.blue_probe
"""The blue robot picks a new direction when an obstacle is this close ahead of its body."""


def camera_range(target_radius: float = BODY_RADIUS) -> float:
    """Farthest distance at which a robot of ``target_radius`` spans ``CAMERA_MIN_PIXELS`` pixels."""
    rad_per_pixel = CAMERA_FOV / CAMERA_WIDTH
    return 2.0 * target_radius / (CAMERA_MIN_PIXELS * rad_per_pixel)
