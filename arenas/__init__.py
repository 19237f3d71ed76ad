"""The simulated world: e-puck, sensors, arenas, Gymnasium environments and rendering.

Knows nothing about tasks, rewards or learning (docs/architecture.md). Names are imported on first use (PEP
562), so that reading a robot or an arena file loads neither numba nor the simulator. ``lifelong.arenas.sensors`` is
the module of sensor kernels; the registry's list of sensors is ``lifelong.arenas.features.sensors()``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from lifelong.arenas import light  # noqa: F401  (registers the built-in light sensor; cheap: no kernel)

_EXPORTS = {
    "EPuckEnv": "env", "EPuckVectorEnv": "env", "RewardFn": "env", "RobotEnv": "env", "RobotVectorEnv": "env",
    "FEATURES": "epuck_body",
    "ArenaError": "errors",
    "PAPER_FEATURES": "features", "Feature": "features", "Sensor": "features", "SensorError": "features",
    "feature_names": "features",
    "env_id": "registry", "register_arenas": "registry",
    "draw_arena": "render", "save_png": "render",
    "RobotSpec": "robot_files", "load_robot": "robot_files", "register_robot": "robot_files",
    "robot_names": "robot_files",
    "RobotReadings": "robot_world", "RobotWorld": "robot_world", "make_world": "robot_world",
    "register_sensor": "sensor_plugins",
    "ArenaSpec": "spec", "arena_from_dict": "spec", "arena_names": "spec", "arena_to_dict": "spec",
    "builtin_arena_names": "spec", "load_arena": "spec", "parse_arena": "spec", "register_arena": "spec",
    "Facts": "world", "Readings": "world", "World": "world",
}
__all__ = ["ArenaError", "ArenaSpec", "EPuckEnv", "EPuckVectorEnv", "FEATURES", "Facts", "Feature", "PAPER_FEATURES",
           "Readings", "RewardFn", "RobotEnv", "RobotReadings", "RobotSpec", "RobotVectorEnv", "RobotWorld",
           "Sensor", "SensorError", "World", "arena_from_dict", "arena_names", "arena_to_dict",
           "builtin_arena_names", "draw_arena", "env_id", "feature_names", "load_arena", "load_robot", "make_world",
           "parse_arena", "register_arena", "register_arenas", "register_robot", "register_sensor", "robot_names",
           "save_png"]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'lifelong.arenas' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"lifelong.arenas.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__


if TYPE_CHECKING:
    from lifelong.arenas.env import EPuckEnv, EPuckVectorEnv, RewardFn, RobotEnv, RobotVectorEnv
    from lifelong.arenas.epuck_body import FEATURES
    from lifelong.arenas.errors import ArenaError
    from lifelong.arenas.features import PAPER_FEATURES, Feature, Sensor, SensorError, feature_names
    from lifelong.arenas.registry import env_id, register_arenas
    from lifelong.arenas.render import draw_arena, save_png
    from lifelong.arenas.robot_files import RobotSpec, load_robot, register_robot, robot_names
    from lifelong.arenas.robot_world import RobotReadings, RobotWorld, make_world
    from lifelong.arenas.sensor_plugins import register_sensor
    from lifelong.arenas.spec import (
        ArenaSpec,
        arena_from_dict,
        arena_names,
        arena_to_dict,
        builtin_arena_names,
        load_arena,
        parse_arena,
        register_arena,
    )
    from lifelong.arenas.world import Facts, Readings, World
