"""The e-puck's compounds of every kind, for ``lifelong experiment kinds``: new primitives whose rewards want
the same actions as a paper primitive's (complementary) or the opposite ones (contradictory), and ORs of the
paper's disjoint pairs. The tasks are task files (``lifelong/data/kinds/``), as a user would write them;
docs/tasks.md states each reward and why.

Every reward keeps the paper's range (per step in [-1, 0.25]), so that a compound's mean or max compares like
ranges. Where driving is how a failure is repaired (finding the light, black floor or a way off it), the reward
leaves out the shared shape's extra cost of driving while failing, as the extras plugin's p4 and p5 do.
"""

from __future__ import annotations

import functools
from importlib import resources

import numpy as np

from lifelong.arenas import Readings
from lifelong.arenas.epuck_body import GROUND_THRESHOLD, IR_MAX_RAW
from lifelong.numerics import portable_math as pm
from lifelong.rewards import FAILING, PROGRESS, progress, shaped

LIGHT_REACH = 1.0
"""Metres from the nearest light at which seeking it fails completely (and fleeing it not at all)."""
FRONT_IR = ("pFL", "pLD", "pRD", "pFR")
"""The forward-facing IR sensors: avoid-front reads only these."""

PRIMITIVES = ("seek-light", "flee-light", "face-light", "flee-blue", "seek-black", "stay-white", "avoid-front")
COMPOUNDS = {
    "contradictory": ("X-light", "X-blue", "X-black"),
    "complementary": ("S-light", "S-black", "S-obstacles"),
    "disjoint": ("C1", "C2", "C3"),
}
"""Each compound by the kind it was built to be; ``lifelong diagnose`` measures what it is."""
ORS = ("O1", "O2", "O3")
"""p1 OR p3, p2 OR p3, p1 OR p2: the ORs of C1-C3's disjoint pairs."""


def _nearest_light(readings: Readings) -> tuple[np.ndarray, np.ndarray]:
    """(distance, bearing) of each robot's nearest light (privileged: rewards may read the truth)."""
    facts = readings.facts
    distances = facts.light_distances()
    rows, nearest = np.arange(len(distances)), distances.argmin(axis=1)
    return distances[rows, nearest], facts.light_bearings()[rows, nearest]


def _no_light(readings: Readings) -> bool:
    return not readings.facts.lights.shape[0]


def seek_light(readings: Readings) -> np.ndarray:
    """seek-light: pays progress made towards the nearest light, fails with the distance to it."""
    if _no_light(readings):
        return np.zeros(len(readings.state))
    distance, bearing = _nearest_light(readings)
    approach = np.maximum(progress(readings) * pm.cos_array(bearing), 0.0)
    return PROGRESS * approach - FAILING * np.minimum(distance / LIGHT_REACH, 1.0)


def flee_light(readings: Readings) -> np.ndarray:
    """flee-light: pays progress made away from the nearest light, fails as the light comes within reach. It
    wants what seek-light does not: where the light is ahead, seek-light drives on and flee-light turns."""
    if _no_light(readings):
        return np.zeros(len(readings.state))
    distance, bearing = _nearest_light(readings)
    retreat = np.maximum(-progress(readings) * pm.cos_array(bearing), 0.0)
    return PROGRESS * retreat - FAILING * (1.0 - np.minimum(distance / LIGHT_REACH, 1.0))


def face_light(readings: Readings) -> np.ndarray:
    """face-light: drive, failing as the heading turns away from the light (x = 1 with the light behind). A
    second way to the place seek-light reaches, so they want the same actions. Progress pays in full whatever
    the heading: paid only while facing the light (``f (1 - x)``), its learner turned on the spot for good."""
    if _no_light(readings):
        return np.zeros(len(readings.state))
    _, bearing = _nearest_light(readings)
    return PROGRESS * progress(readings) - FAILING * (1.0 - pm.cos_array(bearing)) / 2.0


def flee_blue(readings: Readings) -> np.ndarray:
    """flee-blue: drive, keeping the blue robot out of sight (x: the camera recognises it), p2's opposite."""
    return shaped(progress(readings), (readings.camera_count > 0).astype(np.float64))


def seek_black(readings: Readings) -> np.ndarray:
    """seek-black: drive on black floor (x: the share of ground sensors on white), p3's opposite. Driving is
    how the robot finds black, so it costs nothing extra while failing."""
    on = (readings.ground_raw > GROUND_THRESHOLD).mean(axis=1)
    return PROGRESS * progress(readings) * on - FAILING * (1.0 - on)


def stay_white(readings: Readings) -> np.ndarray:
    """stay-white: p3 by another failure, all or nothing: x is 1 while any ground sensor is on black."""
    return shaped(progress(readings), (readings.ground_raw > GROUND_THRESHOLD).any(axis=1).astype(np.float64))


def avoid_front(readings: Readings) -> np.ndarray:
    """avoid-front: p1 by the forward sensors only (x: the strongest of them / 2000)."""
    front = np.max([readings.raw(name) for name in FRONT_IR], axis=0)
    return shaped(progress(readings), front / IR_MAX_RAW)


REWARDS = (seek_light, flee_light, face_light, flee_blue, seek_black, stay_white, avoid_front)


@functools.cache
def register_rewards() -> None:
    """Register the rewards in this process (another process resolves them through the package's
    ``lifelong.rewards`` entry points, as it would a plugin's)."""
    from lifelong.tasks import register_reward

    for fn in REWARDS:
        register_reward(fn, probe=False)


def task_file(name: str):
    """The task file of ``name`` (a primitive or compound above)."""
    return resources.files("lifelong.data").joinpath("kinds", f"{name}.toml")


def task_names() -> list[str]:
    """Every task the kinds experiment adds, constituents first."""
    compounds = [c for kind in COMPOUNDS.values() for c in kind if not c.startswith("C")]
    return [*PRIMITIVES, *compounds, *ORS]
