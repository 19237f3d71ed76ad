"""Many e-pucks, each in its own copy of one arena, stepped with one call: the simulator's hot path.

Robots of different copies never meet. Motion comes from :mod:`arenas.dynamics`, readings from
:mod:`arenas.sensors`; both loop over robots independently, so a world of one robot is exactly the
single-robot environment and the two env forms agree by construction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from arenas.dynamics import step_bodies
from arenas.geometry import Geometry, build_geometry
from arenas.robot import BLUE_PROBE, BLUE_SPEED_FACTOR, BODY_RADIUS, CONTROL_PERIOD, MAX_SPEED
from arenas.sensors import blue_clearance, sense
from arenas.spec import ArenaSpec, free_start_cells


class Readings(NamedTuple):
    """What the world reports after a step, one row per robot. Rewards are pure functions of this."""

    state: np.ndarray
    """(N, 12) int8 binary state ``[pFR pRD pR pRR pRL pL pLD pFL gL gC gR c]``."""
    ir_raw: np.ndarray
    """(N, 8) IR proximity, 0 (nothing within 6 cm) to 2000 (touching)."""
    ground_raw: np.ndarray
    """(N, 3) ground sensors [L, C, R], 100 on white, 900 on black."""
    camera_count: np.ndarray
    """(N,) number of blue objects the camera recognises."""
    action: np.ndarray
    """(N,) the action just taken (-1 after a reset)."""
    forward: np.ndarray
    """(N,) real displacement along the previous heading this step, metres (about 0 when pushing a wall)."""


class World:
    """``num_robots`` independent copies of ``spec``, stepped together.

    Args:
        spec: the arena.
        num_robots: copies to simulate.
        record_trajectories: keep every robot's (x, y) path since its last reset, for rendering.
    """

    def __init__(self, spec: ArenaSpec, num_robots: int = 1, record_trajectories: bool = False) -> None:
        if num_robots < 1:
            raise ValueError(f"num_robots must be >= 1, got {num_robots}")
        self.spec = spec
        self.num_robots = num_robots
        self.geometry: Geometry = build_geometry(spec)
        self.has_blue = spec.blue_robot is not None
        speed = spec.blue_robot.speed if spec.blue_robot and spec.blue_robot.speed else BLUE_SPEED_FACTOR * MAX_SPEED
        self.blue_speed = float(speed)
        self._starts = free_start_cells(spec)
        self._rngs = [np.random.default_rng(i) for i in range(num_robots)]
        self.poses = np.zeros((num_robots, 3))
        self.blue = np.full((num_robots, 2), -10.0)
        self.blue_heading = np.zeros(num_robots)
        self._clearance = np.zeros(num_robots)
        self.trajectories: list[list[tuple[float, float]]] | None = (
            [[] for _ in range(num_robots)] if record_trajectories else None)

    def reset(self, index: int, seed: int | None = None) -> None:
        """Put robot ``index`` at a random free start (its blue robot elsewhere); ``seed`` reseeds its RNG."""
        if seed is not None:
            self._rngs[index] = np.random.default_rng(seed)
        rng = self._rngs[index]
        x, y = self._starts[rng.integers(len(self._starts))]
        self.poses[index] = (x, y, rng.uniform(-np.pi, np.pi))
        if self.has_blue:
            far = np.hypot(self._starts[:, 0] - x, self._starts[:, 1] - y) > 4 * BODY_RADIUS
            self.blue[index] = self._starts[far][rng.integers(int(far.sum()))]
            self.blue_heading[index] = rng.uniform(-np.pi, np.pi)
        if self.trajectories is not None:
            self.trajectories[index] = [(float(x), float(y))]

    def get_state(self) -> dict:
        """Everything that decides the world's future given the actions: poses, blue robots and each robot's
        RNG. With :meth:`set_state` it lets an interrupted training run continue as if never stopped."""
        return {"poses": self.poses.copy(), "blue": self.blue.copy(), "blue_heading": self.blue_heading.copy(),
                "rngs": [rng.bit_generator.state for rng in self._rngs]}

    def set_state(self, state: dict) -> None:
        """Restore what :meth:`get_state` returned, for a world of the same arena and size."""
        if len(state["rngs"]) != self.num_robots:
            raise ValueError(f"a state of {len(state['rngs'])} robots cannot restore a world of {self.num_robots}")
        self.poses[:], self.blue[:], self.blue_heading[:] = state["poses"], state["blue"], state["blue_heading"]
        for rng, rng_state in zip(self._rngs, state["rngs"]):
            rng.bit_generator.state = rng_state

    def reset_all(self, seeds: list[int] | None = None) -> Readings:
        """Reset every robot (robot ``i`` gets ``seeds[i]``) and return the readings at the starts."""
        for i in range(self.num_robots):
            self.reset(i, None if seeds is None else seeds[i])
        return self.readings(np.full(self.num_robots, -1), np.zeros(self.num_robots))

    def step(self, actions: np.ndarray) -> Readings:
        """Hold each robot's action for one control period and return the new readings."""
        actions = np.asarray(actions, dtype=np.int64)
        if self.has_blue:
            self._steer_blue()
        g, (width, height) = self.geometry, self.spec.size
        forward = np.empty(self.num_robots)
        step_bodies(actions, self.poses, self.blue, self.blue_heading, self.blue_speed, self.has_blue,
                    CONTROL_PERIOD, width, height, g.boxes, g.discs, forward)
        if self.trajectories is not None:
            for i, traj in enumerate(self.trajectories):
                traj.append((float(self.poses[i, 0]), float(self.poses[i, 1])))
        return self.readings(actions, forward)

    def _steer_blue(self) -> None:
        """A blue robot that sees an obstacle close ahead turns to a fresh random heading, drawn from its own
        robot's RNG so that a robot's world does not depend on how many others share the batch."""
        blue_clearance(self.blue, self.blue_heading, self.poses, self.geometry.segments, self.geometry.discs,
                       self._clearance)
        for i in np.flatnonzero(self._clearance < BLUE_PROBE):
            self.blue_heading[i] = self._rngs[i].uniform(-np.pi, np.pi)

    def readings(self, actions: np.ndarray, forward: np.ndarray) -> Readings:
        """Run the sensor kernels on the current poses."""
        g, n = self.geometry, self.num_robots
        ir, ground, camera = np.empty((n, 8)), np.empty((n, 3)), np.empty(n, dtype=np.int64)
        state = np.empty((n, 12), dtype=np.int8)
        sense(self.poses, self.blue, self.has_blue, g.segments, g.discs, g.obstacle_segments, g.black_boxes,
              g.black_discs, ir, ground, camera, state)
        return Readings(state, ir, ground, camera, actions, forward)
