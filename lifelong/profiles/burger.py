"""The TurtleBot3 Burger's primitives and compounds: the paper's three tasks re-expressed for its sensors, and
three more, so that ANDs of up to six primitives exist.

Every reward keeps the paper's shape and scale (:func:`lifelong.rewards.shaped`, per step in [-1, 0.25]):
progress ``f`` is the forward displacement as a fraction of the Burger's full step (0.22 m/s x 0.2 s), ``x`` in
[0, 1] how badly the task is failing. They read the robot's own features, never privileged facts. docs/tasks.md
states each and why.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from lifelong.rewards import shaped

if TYPE_CHECKING:
    from lifelong.arenas.robot_world import RobotReadings

ROBOT = "turtlebot3-burger"
DANGER = 0.25
"""b1 fails linearly as the nearest surface comes within this many metres of the body (the e-puck's IR reaches
1.6 body radii; this is 2.2 of the Burger's)."""
OPEN_AHEAD = 1.0
"""b5 fails linearly as the free distance straight ahead drops below this many metres."""


def _progress(readings: RobotReadings) -> np.ndarray:
    return np.minimum(np.maximum(readings.forward / readings.robot.max_step, 0.0), 1.0)


def _lidar_ranges(readings: RobotReadings) -> np.ndarray:
    """(N, sectors) each sector's nearest range in metres, from the centre."""
    lidar = readings.robot.sensor("lidar")
    return lidar.min_range + readings.sensor("lidar").astype(np.float64) * (lidar.max_range - lidar.min_range)


def avoid_obstacles(readings: RobotReadings) -> np.ndarray:
    """b1: drive, keeping every surface more than ``DANGER`` from the body (lidar)."""
    gap = _lidar_ranges(readings).min(axis=1) - readings.robot.body.radius
    return shaped(_progress(readings), np.clip(1.0 - gap / DANGER, 0.0, 1.0))


def follow_blue(readings: RobotReadings) -> np.ndarray:
    """b2: drive after a blue robot while the camera sees one (any bin covered)."""
    lost = (readings.sensor("camera_bins").max(axis=1) <= 0.0).astype(np.float64)
    return shaped(_progress(readings), lost)


def avoid_black(readings: RobotReadings) -> np.ndarray:
    """b3: drive, keeping the reflectance sensors off black (x: the share on black)."""
    return shaped(_progress(readings), readings.sensor("reflectance").astype(np.float64).mean(axis=1))


def seek_light(readings: RobotReadings) -> np.ndarray:
    """b4: drive towards light (x: 1 minus the brightest light sector's reading)."""
    bright = readings.sensor("light").astype(np.float64).max(axis=1)
    return shaped(_progress(readings), 1.0 - np.clip(bright, 0.0, 1.0))


def head_for_open_space(readings: RobotReadings) -> np.ndarray:
    """b5: drive where the way ahead is open (x rises as the front sector's free distance drops below
    ``OPEN_AHEAD``)."""
    lidar = readings.robot.sensor("lidar")
    ahead = lidar.min_range + readings.feature("l00").astype(np.float64) * (lidar.max_range - lidar.min_range)
    gap = ahead - readings.robot.body.radius
    return shaped(_progress(readings), np.clip(1.0 - gap / OPEN_AHEAD, 0.0, 1.0))


def drive_smoothly(readings: RobotReadings) -> np.ndarray:
    """b6: drive without turning hard (x: the turn rate as a fraction of the top rate). It reads the robot's own
    command, so its features are the lidar's front sectors only to see where it is going."""
    return shaped(_progress(readings), np.abs(np.asarray(readings.action, dtype=np.float64)[:, 1]))


REWARDS = (avoid_obstacles, follow_blue, avoid_black, seek_light, head_for_open_space, drive_smoothly)

LIDAR = [f"l{k:02d}" for k in range(24)]
CAMERA = [f"c{k}" for k in range(8)]
TEST_ARENA = "Burger_Test_Arena"


@functools.cache
def register_rewards() -> None:
    """Register b1-b6's rewards before the Burger's tasks are built (without the probe on the Burger's
    readings: tests/lifelong/test_burger.py runs them). A process that only loads a stored Burger task resolves
    them through the package's ``lifelong.rewards`` entry points (pyproject.toml), as it would a plugin's."""
    from lifelong.tasks import register_reward

    for fn in REWARDS:
        register_reward(fn, robot=ROBOT, probe=False)


@functools.cache
def _specs() -> dict:
    from lifelong.tasks import conjunction, primitive

    register_rewards()
    b1 = primitive("b1", avoid_obstacles, LIDAR, "Burger_Training_Arena_1", TEST_ARENA,
                   "Avoid obstacles (TurtleBot3, lidar)")
    b2 = primitive("b2", follow_blue, CAMERA, "Burger_Training_Arena_2", TEST_ARENA,
                   "Follow a blue robot (TurtleBot3, camera)")
    b3 = primitive("b3", avoid_black, ["gL", "gC", "gR"], "Burger_Training_Arena_3", TEST_ARENA,
                   "Avoid black floor (TurtleBot3, reflectance)")
    b4 = primitive("b4", seek_light, ["lL", "lF", "lR"], "Burger_Training_Arena_4", TEST_ARENA,
                   "Seek the light (TurtleBot3, light sensor)")
    b5 = primitive("b5", head_for_open_space, LIDAR, "Burger_Training_Arena_1", TEST_ARENA,
                   "Head for open space (TurtleBot3, lidar)")
    b6 = primitive("b6", drive_smoothly, ["l23", "l00", "l01"], "Burger_Training_Arena_1", TEST_ARENA,
                   "Drive without turning hard (TurtleBot3)")
    parts = {"b1": b1, "b2": b2, "b3": b3, "b4": b4, "b5": b5, "b6": b6}
    compounds = {"B1": ("b1", "b3"), "B2": ("b2", "b3"), "B3": ("b1", "b2"), "B4": ("b1", "b2", "b3"),
                 "B5": ("b1", "b2", "b3", "b4"), "B6": ("b1", "b2", "b3", "b4", "b5"),
                 "B7": ("b1", "b2", "b3", "b4", "b5", "b6")}
    ands = {name: conjunction(name, [parts[p] for p in members], TEST_ARENA, test_arena=TEST_ARENA)
            for name, members in compounds.items()}
    by_min = {f"{name}-min": conjunction(f"{name}-min", [parts[p] for p in members], TEST_ARENA,
                                         test_arena=TEST_ARENA, and_reward="min")
              for name, members in compounds.items()}  # the same ANDs with no partial credit
    return parts | ands | by_min


def burger_tasks() -> dict:
    """b1-b6 with their scaffolds; B1-B4 the paper's four compounds on the Burger (b1^b3, b2^b3, b1^b2,
    b1^b2^b3), B5-B7 the ANDs of the first 4, 5 and 6 primitives; B1-min ... B7-min the same ANDs whose reward
    is the constituents' min, not their mean (no partial credit). Every compound trains and is tested in
    ``Burger_Test_Arena``."""
    return dict(_specs())
