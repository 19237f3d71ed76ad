"""The simulated world: e-puck, sensors, arenas, Gymnasium environments and rendering.

Knows nothing about tasks, rewards or learning (docs/architecture.md).
"""

from lifelong.arenas import light  # noqa: E402,F401  (registers the built-in light sensor)
from lifelong.arenas.env import EPuckEnv, EPuckVectorEnv, RewardFn, RobotEnv, RobotVectorEnv
from lifelong.arenas.epuck_body import FEATURES
from lifelong.arenas.errors import ArenaError
from lifelong.arenas.features import (
    PAPER_FEATURES,
    Feature,
    Sensor,
    SensorError,
    feature_names,
    sensors,
)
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

register_arenas()

__all__ = ["FEATURES", "PAPER_FEATURES", "ArenaError", "ArenaSpec", "EPuckEnv", "EPuckVectorEnv", "Facts", "Feature",
           "Readings", "RewardFn", "RobotEnv", "RobotReadings", "RobotSpec", "RobotVectorEnv", "RobotWorld", "Sensor",
           "SensorError", "World", "arena_from_dict", "arena_to_dict", "load_robot", "make_world", "register_robot",
           "robot_names",
           "arena_names", "builtin_arena_names", "draw_arena", "env_id", "feature_names", "load_arena", "parse_arena",
           "register_arena", "register_arenas",
           "register_sensor", "save_png", "sensors"]
