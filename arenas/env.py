"""Gymnasium environments over :class:`lifelong.arenas.world.World`: one robot, or a batch stepped in one call.

The world has no reward of its own. A task plugs one in as ``reward_fn``: a function of the batched
:class:`~lifelong.arenas.world.Readings` returning one float per robot. Without one, every reward is 0. A reward with a
``reset(mask)`` method remembers something per robot; the environments call it with the robots they reset.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from lifelong.arenas.render import render_top_view
from lifelong.arenas.robot_world import make_world
from lifelong.arenas.spec import ArenaSpec, load_arena
from lifelong.arenas.world import Readings

RewardFn = Callable[[Readings], np.ndarray]
"""Batched reward: readings of N robots in, (N,) float rewards out."""


def _zero_reward(readings: Readings) -> np.ndarray:
    return np.zeros(len(readings.state))


def _reset_hook(reward_fn: RewardFn) -> Callable[[np.ndarray], None] | None:
    reset = getattr(reward_fn, "reset", None)
    return reset if callable(reset) else None


def _info(readings: Readings, i: int) -> dict[str, Any]:
    return readings.info(i)


def _resolve(arena: ArenaSpec | str | Path) -> ArenaSpec:
    return arena if isinstance(arena, ArenaSpec) else load_arena(arena)


def _observed(world, full_state: bool) -> tuple[tuple[str, ...], np.ndarray | slice | None]:
    """The features an environment observes, and their columns in the world's state (None: all of them; a
    slice where they are a run of columns, as the paper's 12 are: cheaper to copy on every step)."""
    features = world.features if full_state else world.observed_features
    if features == world.features:
        return features, None
    columns = [world.features.index(f) for f in features]
    if columns == list(range(columns[0], columns[0] + len(columns))):
        return features, slice(columns[0], columns[0] + len(columns))
    return features, np.array(columns, dtype=np.int64)


class EPuckEnv(gym.Env):
    """The arena's robot in a walled arena: by default an e-puck in one of the paper's 2 m x 2 m arenas.

    An arena that names another robot (``robot = "turtlebot3-burger"``) gets that robot: its observation is a
    ``Box`` of its features in [0, 1] and its actions its robot file's (``Box(-1, 1, (2,))`` for continuous
    (v, w)); ``RobotEnv`` is this class by its general name. What follows describes the e-puck.

    ## Description
    A differential-drive e-puck (body radius 37 mm, wheels 20.5 mm, top wheel speed 6.28 rad/s) with 8 IR
    proximity sensors, 3 ground sensors and a 52x39 camera that recognises the blue robot. Each step holds one
    action for 64 ms.

    ## Action Space
    ``Discrete(3)``: 0 turn left in place, 1 step forward (8.2 mm), 2 turn right in place (18 degrees).

    ## Observation Space
    ``MultiBinary(F)``: one bit per feature of every registered sensor that reads something in this arena,
    named by ``env.features`` (a paper arena: the paper's 12; the light sensor's three where there are lights;
    ``full_state=True``: every registered feature, ``env.world.features``, as the trainer reads them). The
    paper's 12 come first, ``[pFR pRD pR pRR pRL pL pLD pFL gL gC gR c]``: IR bits are raw > 500, ground bits
    raw > 300 (black), ``c`` is 1 when at least one blue robot is recognised. Raw readings are in ``info``.

    ## Rewards
    None of its own: pass ``reward_fn`` (tasks in :mod:`lifelong.tasks` do). Default 0.

    ## Episode End
    Maintenance task: never terminates; truncates after ``max_episode_steps`` if given.

    ## Arguments
    ``arena`` (name, path or :class:`ArenaSpec`), ``reward_fn``, ``max_episode_steps``, ``render_mode``
    (``"rgb_array"``: a top view with the trajectory and the IR rays).

    ## Version History
    v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, arena: ArenaSpec | str | Path = "Test_Arena_4", reward_fn: RewardFn | None = None,
                 max_episode_steps: int | None = None, render_mode: str | None = None,
                 full_state: bool = False) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.spec_arena = _resolve(arena)
        self.world = make_world(self.spec_arena, 1, record_trajectories=True)
        self.features, self._columns = _observed(self.world, full_state)
        self.reward_fn = reward_fn or _zero_reward
        self._reset_reward = _reset_hook(self.reward_fn)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.action_space = self.world.single_action_space
        self.observation_space = self.world.single_observation_space(len(self.features))
        self._steps = 0
        self._last: Readings | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        readings = self.world.reset_all([seed])
        if self._reset_reward is not None:
            self._reset_reward(np.ones(1, dtype=bool))
        self._steps, self._last = 0, readings
        return self._obs(readings.state)[0], _info(readings, 0)

    def _obs(self, state: np.ndarray) -> np.ndarray:
        return state.copy() if self._columns is None else state[:, self._columns].copy()

    def step(self, action: int | np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if isinstance(action, int | np.integer):  # the e-puck's: the common case, kept cheap
            readings = self.world.step(np.array([action]))
        else:
            readings = self.world.step(np.asarray(action)[None] if np.ndim(action) else np.array([int(action)]))
        self._steps += 1
        self._last = readings
        reward = float(self.reward_fn(readings)[0])
        truncated = self.max_episode_steps is not None and self._steps >= self.max_episode_steps
        row = readings.state[0]
        return (row.copy() if self._columns is None else row[self._columns].copy()), reward, False, truncated, \
            readings.info(0)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render_top_view(self.world, robot=0, show_rays=True)


class EPuckVectorEnv(VectorEnv):
    """``num_envs`` e-pucks, each in its own copy of the arena, stepped in one call (what the trainer uses).

    Robot ``i`` after ``reset(seed=s)`` behaves exactly like ``EPuckEnv`` after ``reset(seed=s + i)`` under
    the same actions. Truncated robots are reset in the same step (``AutoresetMode.SAME_STEP``), with
    gymnasium's infos for that mode: ``infos["final_obs"]`` holds each reset robot's last observation (None for
    the others) and ``infos["_final_obs"]`` says which; ``final_info`` / ``_final_info`` likewise.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int, arena: ArenaSpec | str | Path = "Test_Arena_4",
                 reward_fn: RewardFn | None = None, max_episode_steps: int | None = None,
                 render_mode: str | None = None, full_state: bool = False) -> None:
        self.spec_arena = _resolve(arena)
        self.num_envs = num_envs
        self.world = make_world(self.spec_arena, num_envs)
        self.features, self._columns = _observed(self.world, full_state)
        self.reward_fn = reward_fn or _zero_reward
        self._reset_reward = _reset_hook(self.reward_fn)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.single_action_space = self.world.single_action_space
        self.single_observation_space = self.world.single_observation_space(len(self.features))
        self.action_space = batch_space(self.single_action_space, num_envs)
        single = self.single_observation_space
        self.observation_space = (spaces.MultiBinary((num_envs, single.n)) if isinstance(single, spaces.MultiBinary)
                                  else batch_space(single, num_envs))
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self.last_readings: Readings | None = None

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        if seed is None:
            seed = int(np.random.default_rng().integers(2**31))
        seeds = list(seed) if isinstance(seed, list) else [seed + i for i in range(self.num_envs)]
        readings = self.world.reset_all(seeds)
        if self._reset_reward is not None:
            self._reset_reward(np.ones(self.num_envs, dtype=bool))
        self._steps[:] = 0
        self.last_readings = readings
        return self._obs(readings.state), {}

    def _obs(self, state: np.ndarray) -> np.ndarray:
        return state.copy() if self._columns is None else state[:, self._columns].copy()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        readings = self.world.step(actions)
        self.last_readings = readings
        rewards = np.asarray(self.reward_fn(readings), dtype=np.float64)
        obs = self._obs(readings.state)
        self._steps += 1
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = (self._steps >= self.max_episode_steps if self.max_episode_steps is not None
                     else np.zeros(self.num_envs, dtype=bool))
        infos: dict[str, Any] = {}
        if truncated.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(truncated):
                final[i] = obs[i].copy()
            infos = {"final_obs": final, "_final_obs": truncated.copy(), "final_info": {},
                     "_final_info": truncated.copy()}
            for i in np.flatnonzero(truncated):
                self.world.reset(i)
                self._steps[i] = 0
            if self._reset_reward is not None:
                self._reset_reward(truncated.copy())
            obs = self._obs(self.world.readings(readings.action, readings.forward).state)
        return obs, rewards, terminated, truncated, infos

    def render(self) -> np.ndarray | None:
        return render_top_view(self.world, robot=0) if self.render_mode == "rgb_array" else None


RobotEnv = EPuckEnv
"""The one-robot environment by its general name: the arena's robot, whichever it is."""
RobotVectorEnv = EPuckVectorEnv
"""The batched environment by its general name."""
