"""Sensors as a registry, features as their named outputs.

A sensor computes raw readings for every robot of a world at once, one column per feature; a feature's bit in
the binary state that policies read is ``raw > threshold``. The paper's IR, ground and camera sensors are the
first entries, computed together by one fused numba kernel (the hot path); :func:`register_sensor` adds more.

State columns come in one order in every process, whatever order plugins registered their sensors in: the
paper's 12 features first, in the paper's order, then the other sensors sorted by name, each sensor's features
in the order it declares them. Everything that reads a column looks it up by name (:func:`columns`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from lifelong.arenas.epuck_body import (
    CAMERA_NAME,
    GROUND_BLACK_RAW,
    GROUND_NAMES,
    GROUND_THRESHOLD,
    GROUND_WHITE_RAW,
    IR_MAX_RAW,
    IR_NAMES,
    IR_THRESHOLD,
)
from lifelong.arenas.errors import ArenaError

if TYPE_CHECKING:
    from lifelong.arenas.spec import ArenaSpec
    from lifelong.arenas.world import World

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")


class SensorError(ArenaError):
    """A sensor or feature cannot be registered, or a feature no registered sensor provides was asked for."""


@dataclass(frozen=True)
class Feature:
    """One named output of a sensor: a raw value per robot, and its bit ``raw > threshold``."""

    name: str
    threshold: float
    low: float = 0.0
    """Smallest raw value the sensor reports."""
    high: float = 1.0
    """Largest raw value the sensor reports."""
    description: str = ""


SensorFunction = Callable[["World"], np.ndarray]
"""Batched sensor: a world in, (robots, features) float64 raw readings out, computed from the world's state
(``world.poses``, ``world.blue``, ``world.geometry``, ``world.spec``) after each step."""


@dataclass(frozen=True)
class Sensor:
    """A sensor: its name, the features it provides, and how it computes them for every robot at once."""

    name: str
    features: tuple[Feature, ...]
    compute: SensorFunction | None = None
    """None only for the paper's three sensors, which the fused kernel in :mod:`lifelong.arenas.sensors` computes."""
    description: str = ""
    present: Callable[[ArenaSpec], bool] | None = None
    """Whether an arena gives the sensor anything to read (a light sensor needs lights). Where it returns False
    the sensor is not run: its features read their ``low`` raw value, at no cost per step. None: always run."""

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)


PAPER_SENSORS = (
    Sensor("ir", tuple(Feature(n, IR_THRESHOLD, 0.0, IR_MAX_RAW, "IR proximity, 0 (nothing within 6 cm) to 2000 "
                               "(touching)") for n in IR_NAMES), description="8 IR proximity sensors"),
    Sensor("ground", tuple(Feature(n, GROUND_THRESHOLD, GROUND_WHITE_RAW, GROUND_BLACK_RAW, "ground, 100 on white, "
                                   "900 on black") for n in GROUND_NAMES), description="3 ground sensors"),
    Sensor("camera", (Feature(CAMERA_NAME, 0.0, 0.0, 1.0, "blue robots the camera recognises"),),
           description="52x39 camera that recognises blue robots"),
)
PAPER_FEATURES = tuple(f.name for s in PAPER_SENSORS for f in s.features)
"""The paper's binary state vector, in its canonical order: representation #1 of the paper's tasks."""

_SENSORS: dict[str, Sensor] = {s.name: s for s in PAPER_SENSORS}


def add_sensor(sensor: Sensor, probe: Callable[[Sensor], None] | None = None) -> Sensor:
    """Add ``sensor`` to the registry, so worlds built from now on compute it and tasks may name its features;
    ``probe`` runs it first (:func:`lifelong.arenas.sensor_plugins.register_sensor`, what a plugin calls,
    probes it on a small world; a built-in sensor, which its tests run, is added without).

    Raises:
        SensorError: a bad or clashing sensor or feature name, no features, a threshold or range that is not
            finite, or a compute that is not callable. Registering the same definition again is a no-op.
    """
    if not isinstance(sensor, Sensor):
        raise SensorError(f"register_sensor takes an arenas.Sensor, got {type(sensor).__name__}")
    known = _SENSORS.get(sensor.name)
    if known is not None:
        if known == sensor:
            return known
        raise SensorError(f"a sensor named {sensor.name!r} is already registered; give yours another name")
    _check_name(sensor.name, "sensor")
    if not sensor.features:
        raise SensorError(f"sensor {sensor.name!r} declares no features: give it at least one arenas.Feature")
    if not callable(sensor.compute):
        raise SensorError(f"sensor {sensor.name!r}: compute must be a function of the world returning "
                          "(robots, features) raw readings")
    owners = {f: s.name for s in _SENSORS.values() for f in s.feature_names}
    seen: set[str] = set()
    for feature in sensor.features:
        _check_name(feature.name, f"sensor {sensor.name!r}: feature")
        if feature.name in owners:
            raise SensorError(f"sensor {sensor.name!r}: feature {feature.name!r} is already provided by sensor "
                              f"{owners[feature.name]!r}; feature names are global, so choose another")
        if feature.name in seen:
            raise SensorError(f"sensor {sensor.name!r} declares feature {feature.name!r} twice")
        seen.add(feature.name)
        if not all(math.isfinite(v) for v in (feature.threshold, feature.low, feature.high)):
            raise SensorError(f"sensor {sensor.name!r}: feature {feature.name!r} needs a finite threshold and range")
        if feature.low > feature.high:
            raise SensorError(f"sensor {sensor.name!r}: feature {feature.name!r} has low > high")
    if probe is not None:
        probe(sensor)
    _SENSORS[sensor.name] = sensor
    return sensor


def _check_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not _NAME.match(name):
        raise SensorError(f"{what} name {name!r} must start with a letter and hold only letters, digits and _ "
                          "(at most 32 characters)")


def sensors() -> tuple[Sensor, ...]:
    """Every registered sensor, in state-column order."""
    extra = sorted((s for s in _SENSORS.values() if s.compute is not None), key=lambda s: s.name)
    return PAPER_SENSORS + tuple(extra)


def extra_sensors() -> tuple[Sensor, ...]:
    """The registered sensors beyond the paper's three, in state-column order."""
    return sensors()[len(PAPER_SENSORS):]


def feature_names() -> tuple[str, ...]:
    """Every registered feature, in state-column order."""
    return tuple(f for s in sensors() for f in s.feature_names)


def sensor_of(feature: str) -> Sensor:
    """The sensor that provides ``feature``."""
    for s in _SENSORS.values():
        if feature in s.feature_names:
            return s
    raise SensorError(unknown_features_message([feature]))


def unknown_features_message(unknown: Sequence[str]) -> str:
    return (f"unknown feature(s) {', '.join(unknown)}: no registered sensor provides them. Choose from "
            f"{', '.join(feature_names())}, or load the plugin that registers their sensor "
            "(lifelong --plugin MODULE; from Python, import it)")


def canonical(features: Iterable[str]) -> tuple[str, ...]:
    """The features' union in state-column order; names no sensor in this process provides (a task stored by a
    process with a plugin) come last, in the order given: a stored task's, which was this order where its
    plugin was loaded. So a task's features keep their order whether or not its plugin is (sorted, a
    sensor's bL, bF, bR came out bF, bL, bR)."""
    given = tuple(dict.fromkeys(features))
    known = set(feature_names())
    wanted = set(given)
    return tuple(f for f in feature_names() if f in wanted) + tuple(f for f in given if f not in known)


def full_features(features: Iterable[str]) -> tuple[str, ...]:
    """Representation #1 of a task reading ``features``: the paper's 12, plus every feature of each other
    sensor the task reads. For the paper's tasks that is exactly the paper's state vector."""
    wanted = set(features)
    extra = [f for s in extra_sensors() if wanted.intersection(s.feature_names) for f in s.feature_names]
    return canonical((*PAPER_FEATURES, *extra, *wanted))


def columns(features: Sequence[str], available: Sequence[str]) -> np.ndarray:
    """Column indices of ``features`` in a state whose columns are ``available``."""
    index = {name: i for i, name in enumerate(available)}
    missing = [f for f in features if f not in index]
    if missing:
        raise SensorError(unknown_features_message(missing))
    return np.array([index[f] for f in features], dtype=np.int64)


def robot_features(robot: str | None) -> tuple[str, ...]:
    """Every feature a robot's world provides, in column order: the sensor registry's for the e-puck's world
    (plugin sensors included), the robot file's sensors' for any other."""
    from lifelong.arenas.robot_files import load_robot

    spec = load_robot(robot)
    return tuple(feature_names()) if spec.epuck_world else spec.features
