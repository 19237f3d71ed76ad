"""The Khepera's plugin: importing it registers the robot, its arena, its rewards and its profile, all from the
files beside it (``--plugin khepera_robot`` with this folder on PYTHONPATH). No line of the library changes."""

from pathlib import Path

import numpy as np

import lifelong
from lifelong.rewards import shaped

HERE = Path(__file__).parent
lifelong.register_robot(HERE / "khepera.toml")
lifelong.register_arena(HERE / "Khepera_Arena.toml")


def _progress(readings):
    return np.clip(readings.forward / readings.robot.max_step, 0.0, 1.0)


def avoid_obstacles(readings):
    """k1: drive, keeping the ring range sensor's nearest sector clear."""
    return shaped(_progress(readings), np.clip(1.0 - readings.sensor("lidar").min(axis=1) / 0.3, 0.0, 1.0))


def seek_light(readings):
    """k2: drive towards the light."""
    return shaped(_progress(readings), 1.0 - np.clip(readings.sensor("light").max(axis=1), 0.0, 1.0))


def avoid_black(readings):
    """k3: drive, keeping the ground sensors off black."""
    return shaped(_progress(readings), readings.sensor("reflectance").astype(np.float64).mean(axis=1))


for _fn in (avoid_obstacles, seek_light, avoid_black):
    lifelong.register_reward(_fn, robot="khepera")

RING = [f"l{k:02d}" for k in range(8)]


def tasks():
    """k1-k3 and their ANDs in C1-C4's pattern, all in Khepera_Arena (the profile names this function)."""
    arena = "Khepera_Arena"
    k1 = lifelong.primitive("k1", avoid_obstacles, RING, arena, description="Avoid obstacles (Khepera)")
    k2 = lifelong.primitive("k2", seek_light, ["lL", "lF", "lR"], arena, description="Seek the light (Khepera)")
    k3 = lifelong.primitive("k3", avoid_black, ["gL", "gR"], arena, description="Avoid black floor (Khepera)")
    parts = {"k1": k1, "k2": k2, "k3": k3}
    ands = {"K1": (k1, k3), "K2": (k2, k3), "K3": (k1, k2), "K4": (k1, k2, k3)}
    return parts | {name: lifelong.conjunction(name, list(members)) for name, members in ands.items()}


lifelong.register_profile(HERE / "khepera.profile.toml")
