"""Registering a plugin's sensor: checked by the registry (:func:`lifelong.arenas.features.add_sensor`), then run
once on a world of two robots, so that a broken one fails at registration, named, and not in the middle of a
training run. It sits above both the registry and the world, which the probe needs."""

from __future__ import annotations

import numpy as np
from lifelong.arenas.features import Sensor, SensorError, add_sensor
from lifelong.arenas.spec import ArenaSpec
from lifelong.arenas.world import World


def register_sensor(sensor: Sensor, probe: bool = True) -> Sensor:
    """Add ``sensor`` to the registry (what a plugin calls), so worlds built from now on compute it and tasks may
    name its features. ``probe``: run it once on a small world first (building that world costs about 0.2 s).

    Raises:
        SensorError: a bad or clashing sensor or feature name, no features, a threshold or range that is not
            finite, a compute that is not callable, or one that fails or returns the wrong shape on the probe
            world. Registering the same definition again is a no-op.
    """
    return add_sensor(sensor, _probe if probe else None)


def _probe(sensor: Sensor) -> None:
    world = World(ArenaSpec(name="probe"), 2)
    world.reset_all([0, 1])
    try:
        raw = np.asarray(sensor.compute(world), dtype=np.float64)
    except Exception as exc:  # a user's sensor can raise anything; say which and what, in one line
        raise SensorError(f"sensor {sensor.name!r} failed on a world of 2 robots: {type(exc).__name__}: "
                          f"{exc}") from None
    if raw.shape != (2, len(sensor.features)):
        raise SensorError(f"sensor {sensor.name!r} returned shape {raw.shape} for 2 robots; it must return "
                          f"(robots, features) = (2, {len(sensor.features)})")
    if not np.isfinite(raw).all():
        raise SensorError(f"sensor {sensor.name!r} returned NaN or inf; raw readings must be finite")
