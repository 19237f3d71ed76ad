"""The light sensor: three sectors (left, front, right) that read the arena's lights along a clear line of sight.

A built-in sensor registered like any plugin's, through :func:`lifelong.arenas.features.add_sensor`. Its kernel,
:func:`lifelong.arenas.sensors.sense_light`, is batched over robots and lights.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from lifelong.arenas.features import Feature, Sensor, add_sensor

if TYPE_CHECKING:
    from lifelong.arenas.spec import ArenaSpec


def _read_lights(world) -> np.ndarray:
    from lifelong.arenas.sensors import sense_light  # numba: loaded with the world that reads it

    g = world.geometry
    out = np.empty((world.num_robots, 3))
    sense_light(world.poses, g.lights, g.obstacle_segments, g.discs, out)
    return out


def _has_lights(spec: ArenaSpec) -> bool:
    return bool(spec.lights)


LIGHT_THRESHOLD = 0.05
"""A sector's bit is on when its brightest visible light reads above this: a light of intensity 1 within 2 m."""

LIGHT_SENSOR = add_sensor(Sensor(
    "light",
    tuple(Feature(name, LIGHT_THRESHOLD, 0.0, 1.0, f"brightest visible light {where}, intensity / (1 + (d/0.5)^2)")
          for name, where in (("lL", "to the left (30-180 deg)"), ("lF", "ahead (within 30 deg)"),
                              ("lR", "to the right (30-180 deg)"))),
    _read_lights, "ambient light sensor in three sectors, occluded by obstacles", present=_has_lights),
)  # built in, so not probed: its tests run it (tests/arenas/test_features.py)
