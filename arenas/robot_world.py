"""Many robots of a robot file other than the e-puck's, each in its own copy of one arena, stepped with one call.

A :class:`RobotWorld` is a :class:`~lifelong.arenas.world.World` (starts, blue robots, state save and restore,
trajectories) whose robot is a disc of the robot file's size, driven at continuous (v, w) or at a file's
discrete actions, and whose observation is the robot's own features as floats: lidar sectors, camera bins,
reflectance, light and the e-puck's kinds of sensor on this body (IR, ground and camera bits), each in [0, 1].
The kernels are :mod:`lifelong.arenas.scanners` and
:func:`lifelong.arenas.dynamics.step_velocities`.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from lifelong.arenas.dynamics import step_velocities
from lifelong.arenas.features import SensorError
from lifelong.arenas.robot_files import EPUCK, Camera, CameraBins, Ground, Ir, Lidar, LightSensor, Reflectance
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
        """(N, k) the columns of the robot's sensors of type ``kind``, in the robot file's order (one sensor's
        alone: read its features by name)."""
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
        self._placed: list[tuple[object, slice, dict]] = []
        """Each sensor, its columns of the state and what its kernel keeps between steps."""
        columns: dict[str, list[int]] = {}
        start = 0
        for sensor in robot.sensors:
            where = slice(start, start + len(sensor.names))
            columns.setdefault(sensor.type, []).extend(range(where.start, where.stop))
            self._placed.append((sensor, where, self._kernel_state(sensor)))
            start = where.stop
        self.slices: dict[str, slice | np.ndarray] = {
            kind: slice(cols[0], cols[-1] + 1) if cols == list(range(cols[0], cols[-1] + 1)) else np.array(cols)
            for kind, cols in columns.items()}
        """Each sensor type's columns: a slice, or the columns of several sensors of that type."""
        self.lidar: Lidar | None = robot.sensor("lidar")
        self._light_out = np.empty((self.num_robots, 3))
        drive, body = robot.drive, robot.body
        self.limits = np.array([robot.max_speed, robot.max_turn_rate])
        self._wheel_limit = max(robot.max_speed, robot.max_turn_rate * body.axle_length / 2.0)
        self._half_axle = body.axle_length / 2.0
        self.control_period = drive.control_period
        if not robot.continuous:
            self._velocities = np.array([robot.actions.speed, robot.actions.turn]).T * self.limits

    def _kernel_state(self, sensor) -> dict:
        """What a sensor's kernel needs from step to step (beam directions and ranges, a camera's reach...)."""
        if isinstance(sensor, Lidar):
            cb, sb = beam_directions(sensor)
            return {"cb": cb, "sb": sb, "ranges": np.empty((self.num_robots, sensor.beams))}
        if isinstance(sensor, Ir):  # rays from the centre at each bearing, to the body's edge plus its reach
            bearings = np.array(sensor.bearings, dtype=np.float64)
            return {"cb": np.cos(bearings), "sb": np.sin(bearings), "ranges": np.empty((self.num_robots,
                                                                                         len(bearings)))}
        if isinstance(sensor, CameraBins | Camera):
            return {"range": 2.0 * self.radius / (sensor.min_pixels * sensor.fov / sensor.width),
                    "share": np.empty((self.num_robots, 1))}
        if isinstance(sensor, Reflectance | Ground):
            return {"offsets": np.array(sensor.offsets, dtype=np.float64),
                    "black": np.empty((self.num_robots, len(sensor.names)), np.float32)}
        return {}

    @property
    def features(self) -> tuple[str, ...]:
        return self.features_

    @property
    def observed_features(self) -> tuple[str, ...]:
        """Every feature but the light sensors' in an arena without lights."""
        idle = set() if self.spec.lights else {n for s, _, _ in self._placed if isinstance(s, LightSensor)
                                                for n in s.names}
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
        width, height = self.spec.size
        lit = False
        for sensor, where, k in self._placed:
            if isinstance(sensor, Lidar):
                lidar_scan(self.poses, k["cb"], k["sb"], sensor.max_range, width, height, g.obstacle_segments,
                           g.discs, self.blue, self.radius, k["ranges"], sensor.fov is None)
                lidar_sectors(k["ranges"], sensor.sectors, sensor.min_range, sensor.max_range, state, where.start)
            elif isinstance(sensor, CameraBins):
                camera_bins(self.poses, self.blue, self.radius, sensor.fov, k["range"], g.obstacle_segments,
                            g.discs, state, where.start, sensor.bins)
            elif isinstance(sensor, Reflectance):
                reflectance(self.poses, k["offsets"], g.black_boxes, g.black_discs, state, where.start)
            elif isinstance(sensor, Ir):  # the e-puck's model on this body: raw falls linearly over the reach
                lidar_scan(self.poses, k["cb"], k["sb"], self.radius + sensor.range, width, height,
                           g.obstacle_segments, g.discs, self.blue, self.radius, k["ranges"], False)
                gap = np.maximum(k["ranges"] - self.radius, 0.0)
                raw = np.where(gap < sensor.range, sensor.max_raw * (1.0 - gap / sensor.range), 0.0)
                state[:, where] = raw > sensor.threshold
            elif isinstance(sensor, Ground):  # a bit per sensor: its raw reading (black or white) over threshold
                reflectance(self.poses, k["offsets"], g.black_boxes, g.black_discs, k["black"], 0)
                raw = np.where(k["black"] > 0.5, sensor.black_raw, sensor.white_raw)
                state[:, where] = raw > sensor.threshold
            elif isinstance(sensor, Camera):  # one bit: a blue robot recognised anywhere in the field of view
                camera_bins(self.poses, self.blue, self.radius, sensor.fov, k["range"], g.obstacle_segments, g.discs,
                            k["share"], 0, 1)
                state[:, where] = k["share"] > 0.0
            elif isinstance(sensor, LightSensor):
                if not lit:  # every light sensor reads the same sectors
                    sense_light(self.poses, g.lights, g.obstacle_segments, g.discs, self._light_out)
                    lit = True
                state[:, where] = np.minimum(self._light_out, 1.0)
        return RobotReadings(state, actions, forward, self)

    def ray_ranges(self) -> np.ndarray:
        """(N, beams) the (first) lidar's last scan: each beam's range from the robot's centre (m)."""
        return next(k["ranges"] for s, _, k in self._placed if isinstance(s, Lidar)).copy()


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
