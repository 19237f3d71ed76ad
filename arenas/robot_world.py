"""Many robots of a robot file other than the e-puck's, each in its own copy of one arena, stepped with one call.

A :class:`RobotWorld` is a :class:`~lifelong.arenas.world.World` (starts, blue robots, state save and restore,
trajectories) whose robot is a disc of the robot file's size, driven at continuous (v, w) or at a file's
discrete actions, and whose observation is the robot's own features as floats: lidar sectors, camera bins,
reflectance and light, each in [0, 1]. The kernels are :mod:`lifelong.arenas.scanners` and
:func:`lifelong.arenas.dynamics.step_velocities`.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from lifelong.arenas.dynamics import step_velocities
from lifelong.arenas.features import SensorError
from lifelong.arenas.robot_files import EPUCK, CameraBins, Lidar, LightSensor, Reflectance
from lifelong.arenas.scanners import (
    beam_directions,
    camera_bins,
    drive_limits,
    lidar_scan,
    lidar_sectors,
    reflectance,
)
from lifelong.arenas.sensors import blue_clearance, sense_light
from lifelong.arenas.spec import ArenaSpec
from lifelong.arenas.world import Facts, Readings, World


class RobotReadings:
    """What a :class:`RobotWorld` reports after a step, one row per robot: rewards are functions of this.

    ``state`` (N, F) float32 holds every feature, named by ``features``; ``feature(name)`` reads one column,
    ``sensor(type)`` a sensor's columns (``"lidar"``, ``"camera_bins"``, ``"reflectance"``, ``"light"``),
    ``action`` the (v, w) each robot was driven at as fractions of its limits, ``forward`` its displacement
    along its previous heading (m), ``facts`` the privileged truth.
    """

    __slots__ = ("state", "action", "forward", "_world", "_clock", "_facts")

    def __init__(self, state: np.ndarray, action: np.ndarray, forward: np.ndarray, world: RobotWorld) -> None:
        self.state, self.action, self.forward, self._world = state, action, forward, world
        self._clock = world._clock
        self._facts: Facts | None = None

    @property
    def features(self) -> tuple[str, ...]:
        return self._world.features

    @property
    def robot(self):
        """The robot's :class:`~lifelong.arenas.robot_files.RobotSpec` (its limits scale a reward's progress)."""
        return self._world.robot

    @property
    def steps(self) -> np.ndarray:
        return self._clock - self._world._reset_clock

    def feature(self, name: str) -> np.ndarray:
        """(N,) value of feature ``name`` in [0, 1]."""
        index = self._world.index
        if name not in index:
            raise SensorError(f"the {self._world.robot.name} has no feature {name!r}; its features: "
                              f"{', '.join(self.features)}")
        return self.state[:, index[name]]

    raw = feature

    def sensor(self, kind: str) -> np.ndarray:
        """(N, k) the columns of the robot's sensor of type ``kind``."""
        if kind not in self._world.slices:
            raise SensorError(f"the {self._world.robot.name} carries no {kind} sensor; it carries "
                              f"{', '.join(self._world.slices)}")
        return self.state[:, self._world.slices[kind]]

    @property
    def facts(self) -> Facts:
        """Privileged per-robot truth at this step; read it during the step (in the reward)."""
        if self._facts is None:
            world = self._world
            if world._clock != self._clock:
                raise SensorError("these readings are from an earlier step: the world has moved on since, so their "
                                  "facts are gone. Read readings.facts in the reward, during the step")
            self._facts = Facts(world.poses.copy(), world.steps, world.blue.copy(), world.geometry.lights)
        return self._facts

    def info(self, i: int) -> dict:
        return {"forward": float(self.forward[i])}


class RobotWorld(World):
    """``num_robots`` independent copies of ``spec`` with its robot (not the e-puck), stepped together."""

    def _setup_sensors(self) -> None:
        robot = self.robot
        if robot.name == EPUCK:
            raise SensorError("the e-puck runs in lifelong.arenas.World; RobotWorld simulates other robots")
        self.features_ = robot.features
        self.index = {name: i for i, name in enumerate(self.features_)}
        self.slices: dict[str, slice] = {}
        start = 0
        for sensor in robot.sensors:
            self.slices[sensor.type] = slice(start, start + len(sensor.names))
            start += len(sensor.names)
        self.lidar: Lidar | None = robot.sensor("lidar")
        self.camera: CameraBins | None = robot.sensor("camera_bins")
        self.downward: Reflectance | None = robot.sensor("reflectance")
        self.light: LightSensor | None = robot.sensor("light")
        if self.lidar is not None:
            self._cb, self._sb = beam_directions(self.lidar)
            self._ranges = np.empty((self.num_robots, self.lidar.beams))
        if self.camera is not None:
            per_pixel = self.camera.fov / self.camera.width
            self.camera_range = 2.0 * self.radius / (self.camera.min_pixels * per_pixel)
        if self.downward is not None:
            self._offsets = np.array(self.downward.offsets, dtype=np.float64)
        self._light_out = np.empty((self.num_robots, 3))
        drive, body = robot.drive, robot.body
        self.limits = np.array([robot.max_speed, robot.max_turn_rate])
        self._wheel_limit = max(robot.max_speed, robot.max_turn_rate * body.axle_length / 2.0)
        self._half_axle = body.axle_length / 2.0
        self.control_period = drive.control_period
        if not robot.continuous:
            self._velocities = np.array([robot.actions.speed, robot.actions.turn]).T * self.limits

    @property
    def features(self) -> tuple[str, ...]:
        return self.features_

    @property
    def observed_features(self) -> tuple[str, ...]:
        """Every feature but a light sensor's in an arena without lights."""
        idle = () if self.light is None or self.spec.lights else self.light.names
        return tuple(f for f in self.features_ if f not in idle)

    def single_observation_space(self, features: int | None = None) -> spaces.Space:
        """Every observed feature in [0, 1] (``features`` of them, if given)."""
        return spaces.Box(0.0, 1.0, (len(self.observed_features) if features is None else features,), np.float32)

    @property
    def single_action_space(self) -> spaces.Space:
        """(v, w) as fractions of the drive limits, or the robot file's named actions."""
        if self.robot.continuous:
            return spaces.Box(-1.0, 1.0, (2,), np.float32)
        return spaces.Discrete(len(self.robot.actions.names))

    def velocities(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (m/s, rad/s) each robot drives at for ``actions``, and the actions as the robot takes them
        (clipped to [-1, 1] and to what the wheels allow together)."""
        if self.robot.continuous:
            command = np.asarray(actions, dtype=np.float64).reshape(self.num_robots, 2)
        else:  # a named action is a command too: its fractions of the limits
            command = self._velocities[np.asarray(actions, dtype=np.int64).reshape(self.num_robots)] / self.limits
        velocity, taken = np.empty((self.num_robots, 2)), np.empty((self.num_robots, 2))
        drive_limits(command, self.limits, self._half_axle, self._wheel_limit, velocity, taken)
        return velocity, taken

    def step(self, actions: np.ndarray) -> RobotReadings:
        """Drive each robot at its action for one control period and return the new readings."""
        velocity, taken = self.velocities(actions)
        if self.has_blue:
            self._steer_blue()
        g, (width, height) = self.geometry, self.spec.size
        forward = np.empty(self.num_robots)
        step_velocities(velocity, self.poses, self.blue, self.blue_heading, self.blue_speed, self.control_period,
                        width, height, g.boxes, g.discs, self.radius, forward)
        self._clock += 1
        if self.trajectories is not None:
            for i, traj in enumerate(self.trajectories):
                traj.append((float(self.poses[i, 0]), float(self.poses[i, 1])))
        return self.readings(taken, forward)

    def reset_all(self, seeds: list[int] | None = None) -> RobotReadings:
        for i in range(self.num_robots):
            self.reset(i, None if seeds is None else seeds[i])
        return self.readings(np.zeros((self.num_robots, 2)), np.zeros(self.num_robots))

    def _steer_blue(self) -> None:
        blue_clearance(self.blue, self.blue_heading, self.poses, self.geometry.segments, self.geometry.discs,
                       self.radius, self._clearance)
        blocked = self._clearance < self.robot.blue_probe
        if blocked.any():
            for i, k in zip(*np.nonzero(blocked)):
                self.blue_heading[i, k] = self._rngs[i].uniform(-np.pi, np.pi)

    def readings(self, actions: np.ndarray, forward: np.ndarray) -> RobotReadings:
        """Run every sensor the robot carries on the current poses."""
        g, n = self.geometry, self.num_robots
        state = np.empty((n, len(self.features_)), np.float32)
        if self.lidar is not None:
            lidar = self.lidar
            width, height = self.spec.size
            lidar_scan(self.poses, self._cb, self._sb, lidar.max_range, width, height, g.obstacle_segments, g.discs,
                       self.blue, self.radius, self._ranges, lidar.fov is None)
            lidar_sectors(self._ranges, lidar.sectors, lidar.min_range, lidar.max_range, state,
                          self.slices["lidar"].start)
        if self.camera is not None:
            camera_bins(self.poses, self.blue, self.radius, self.camera.fov, self.camera_range, g.obstacle_segments,
                        g.discs, state, self.slices["camera_bins"].start, self.camera.bins)
        if self.downward is not None:
            reflectance(self.poses, self._offsets, g.black_boxes, g.black_discs, state,
                        self.slices["reflectance"].start)
        if self.light is not None:
            sense_light(self.poses, g.lights, g.obstacle_segments, g.discs, self._light_out)
            state[:, self.slices["light"]] = np.minimum(self._light_out, 1.0)
        return RobotReadings(state, actions, forward, self)

    def ray_ranges(self) -> np.ndarray:
        """(N, beams) the last scan's beam ranges from each robot's centre (m)."""
        return self._ranges.copy()


def probe_readings(robot: str | None, robots: int = 2) -> RobotReadings:
    """Plain readings of ``robots`` robots of ``robot`` in an empty arena, at rest: what a reward is checked on."""
    from lifelong.arenas.robot_files import load_robot

    if load_robot(robot).epuck_world:
        return Readings.probe(robots)
    radius = load_robot(robot).body.radius
    side = max(2.0, 12 * radius)
    world = RobotWorld(ArenaSpec(name="probe", robot=robot, size=(side, side)), robots)
    return world.reset_all(list(range(robots)))


def make_world(spec: ArenaSpec, num_robots: int = 1, record_trajectories: bool = False) -> World:
    """The world for ``spec``'s robot: :class:`World` for the e-puck, :class:`RobotWorld` for any other."""
    cls = World if spec.robot_spec.epuck_world else RobotWorld
    return cls(spec, num_robots, record_trajectories)
