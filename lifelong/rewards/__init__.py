"""The built-in primitives' rewards: pure, batched functions of the world's readings, all in [-1, 0.25].

All three share one shape, so their ranges match (the paper assumes equal ranges). Progress ``f`` is the real
forward displacement as a fraction of a full step (0 when pushing a wall, never negative); ``x`` in [0, 1] is
how badly the task is failing right now:

    r = P * f * (1 - x)  -  x * (B + Q * f)        P = 0.25, B = 0.25, Q = 0.75

Failing costs ``B`` whatever the robot does, and driving on while failing costs ``Q`` more. ``Q`` is three times
``P`` on purpose: in an AND of n <= 3 tasks (the mean of their rewards) the other tasks' progress pays at most
``(n - 1) * P / n`` for driving on, so driving on while one constituent fails always scores below turning away.
With the paper's symmetric shape (progress minus failure) a compound learner drove straight across black
floor, since p1's progress reward paid for it; see docs/tasks.md.

The three rewards run as one numba loop each: they are on the hot path of every training and test step, and
composed of the numpy helpers below (which stay, for rewards users write) they cost as much as the physics at
32 robots. The loops do the helpers' arithmetic in the helpers' order, so they return the same numbers bit for
bit (tests/lifelong/test_rewards.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lifelong.arenas.epuck_body import GROUND_THRESHOLD, IR_MAX_RAW, MAX_STEP
from lifelong.errors import InputError
from lifelong.rewards.shape import FAILING, FAILING_FORWARD, PROGRESS

if TYPE_CHECKING:
    from lifelong.arenas.world import Readings



def progress(readings: Readings) -> np.ndarray:
    """Forward displacement this step as a fraction of a full forward step, in [0, 1]."""
    return np.minimum(np.maximum(readings.forward * (1.0 / MAX_STEP), 0.0), 1.0)  # np.clip costs 4x more


def shaped(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The shared reward shape, from progress ``f`` and failure ``x`` (both in [0, 1])."""
    return f * (PROGRESS - (PROGRESS + FAILING_FORWARD) * x) - FAILING * x  # = P f (1 - x) - x (B + Q f)


def obstacle_failure(readings: Readings) -> np.ndarray:
    """p1's x: the strongest IR reading / 2000."""
    return readings.ir_raw.max(axis=1) / IR_MAX_RAW


def lost_failure(readings: Readings) -> np.ndarray:
    """p2's x: 1 while the camera does not recognise the blue robot, else 0."""
    return (readings.camera_count == 0).astype(np.float64)


def black_failure(readings: Readings) -> np.ndarray:
    """p3's x: the share of ground sensors on black."""
    return (readings.ground_raw > GROUND_THRESHOLD).mean(axis=1)


def avoid_obstacles(readings: Readings) -> np.ndarray:
    """p1: drive, keeping every IR sensor quiet (``shaped(progress, obstacle_failure)``)."""
    out = np.empty(len(readings.forward))
    (_loops or _load()).obstacle_loop(readings.forward, readings.ir_raw, out)
    return out


def follow_blue(readings: Readings) -> np.ndarray:
    """p2: drive after the blue robot while the camera recognises it (``shaped(progress, lost_failure)``)."""
    out = np.empty(len(readings.forward))
    (_loops or _load()).lost_loop(readings.forward, readings.camera_count, out)
    return out


def avoid_black(readings: Readings) -> np.ndarray:
    """p3: drive, keeping the ground sensors off black (``shaped(progress, black_failure)``)."""
    out = np.empty(len(readings.forward))
    (_loops or _load()).black_loop(readings.forward, readings.ground_raw, out)
    return out


_loops = None
"""The numba loops (:mod:`lifelong.rewards.loops`), loaded at a reward's first call: a command
that only defines or lists tasks loads no compiler."""


def _load():
    global _loops
    from lifelong.rewards import loops

    _loops = loops
    return _loops


class StatefulReward:
    """Base of rewards that remember something per robot (where it has been, what it has reached).

    Subclass it, keep the memory in numpy arrays with one row per robot, and implement:

    - ``reset(mask)``: forget what robots ``mask`` (a bool array, one per robot) remember. The environment
      calls it with every robot at the start and with the robots it resets later; the first call tells the
      reward how many robots there are.
    - ``__call__(readings)``: the (N,) rewards of a step, updating the memory.

    Every ndarray attribute is the state that checkpoints save and restore (override :meth:`get_state` and
    :meth:`set_state` to choose otherwise), so a resumed run ends with the uninterrupted run's weights. The
    library builds one instance per environment from the registered class, so instances never share memory.
    """

    def reset(self, mask: np.ndarray) -> None:
        raise NotImplementedError

    def __call__(self, readings: Readings) -> np.ndarray:
        raise NotImplementedError

    def get_state(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in vars(self).items() if isinstance(v, np.ndarray)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        mine = self.get_state()
        for key, value in state.items():
            if key not in mine or np.shape(value) != mine[key].shape:
                raise InputError(f"{type(self).__name__}: saved reward state {key!r} of shape {np.shape(value)} does "
                                 f"not fit this reward (expected {mine.get(key, np.empty(0)).shape}); the checkpoint "
                                 "belongs to another reward or robot count")
            setattr(self, key, np.array(value, dtype=mine[key].dtype))


def reward_state(reward_fn) -> dict[str, np.ndarray]:
    """What a reward remembers, for checkpoints (nothing for a plain function)."""
    get = getattr(reward_fn, "get_state", None)
    return dict(get()) if callable(get) else {}


def load_reward_state(reward_fn, state: dict[str, np.ndarray]) -> None:
    """Restore what :func:`reward_state` returned; a plain function takes nothing."""
    put = getattr(reward_fn, "set_state", None)
    if callable(put) and state:
        put(state)
