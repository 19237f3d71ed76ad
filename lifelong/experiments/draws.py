"""Compounds drawn from primitives, as the composition limit and a drawn stream make them, and what an arena
must hold for a compound's constituents to be measurable in it."""

from __future__ import annotations

from lifelong.arenas import ArenaSpec
from lifelong.arenas.features import sensor_of

NEEDS = {"reflectance": "black floor", "ground": "black floor", "camera_bins": "a blue robot", "camera": "a blue robot",
         "light": "a light"}
"""What an arena must hold for another robot's sensor of each type to read anything (the lidar always does)."""


def arena_lacks(arena: ArenaSpec, features: tuple[str, ...]) -> list[str]:
    """What ``arena`` lacks for these features ever to fire, one entry per sensor (``black floor (gL, gR)``)."""
    by_sensor: dict[str, tuple[str, list[str]]] = {}
    if not arena.robot_spec.epuck_world:
        holds = {"reflectance": bool(arena.black_regions), "camera_bins": bool(arena.blue_robots),
                 "light": bool(arena.lights)}
        for feature in features:
            kind = arena.robot_spec.sensor_of(feature).type
            if not holds.get(kind, True):
                by_sensor.setdefault(kind, (NEEDS[kind], []))[1].append(feature)
        return [f"{what} ({', '.join(names)})" for what, names in by_sensor.values()]
    for feature in features:
        sensor = sensor_of(feature)
        if sensor.name == "ground" and not arena.black_regions:
            what = "black floor"
        elif sensor.name == "camera" and not arena.blue_robots:
            what = "a blue robot"
        elif sensor.present is not None and not sensor.present(arena):
            what = f"what the {sensor.name} sensor reads"
        else:
            continue
        by_sensor.setdefault(sensor.name, (what, []))[1].append(feature)
    return [f"{what} ({', '.join(names)})" for what, names in by_sensor.values()]
