"""Many e-pucks, each in its own copy of one arena, stepped with one call: the simulator's hot path.

Robots of different copies never meet. Motion comes from :mod:`lifelong.arenas.dynamics`, readings from
:mod:`lifelong.arenas.sensors`; both loop over robots independently, so a world of one robot is exactly the
single-robot environment and the two env forms agree by construction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from lifelong.arenas.dynamics import step_bodies
from lifelong.arenas.epuck_body import ACTION_NAMES, BLUE_PROBE, BODY_RADIUS, CONTROL_PERIOD
from lifelong.arenas.features import (
    PAPER_FEATURES,
    PAPER_SENSORS,
    Sensor,
    SensorError,
    columns,
    extra_sensors,
    feature_names,
    sensor_of,
    unknown_features_message,
)
from lifelong.arenas.geometry import Geometry, build_geometry
from lifelong.arenas.sensors import blue_clearance, ray_distances, sense
from lifelong.arenas.spec import ArenaSpec, free_start_cells

from lifelong.numerics import portable_math as pm

_PAPER_WIDTH = len(PAPER_FEATURES)


@dataclass(frozen=True)
class Facts:
    """Privileged per-robot truth that no policy sees: for rewards, analysis and scripted experts."""

    pose: np.ndarray
    """(N, 3) x, y (metres) and heading (radians, counter-clockwise from +x)."""
    steps: np.ndarray
    """(N,) steps since the robot's last reset."""
    blue: np.ndarray
    """(N, K, 2) positions of each robot's K blue robots."""
    lights: np.ndarray
    """(L, 3) x, y and intensity of the arena's lights (the same for every robot)."""

    @property
    def robots(self) -> np.ndarray:
        """(N,) each row's robot index in the batch."""
        return np.arange(len(self.pose))

    def blue_distances(self) -> np.ndarray:
        """(N, K) centre-to-centre distance from each e-puck to each of its blue robots."""
        return pm.hypot_array(self.blue[..., 0] - self.pose[:, None, 0], self.blue[..., 1] - self.pose[:, None, 1])

    def _to_lights(self) -> tuple[np.ndarray, np.ndarray]:
        return (self.lights[None, :, 0] - self.pose[:, None, 0], self.lights[None, :, 1] - self.pose[:, None, 1])

    def light_distances(self) -> np.ndarray:
        """(N, L) distance from each e-puck's centre to each light."""
        dx, dy = self._to_lights()
        return pm.hypot_array(dx, dy)

    def light_bearings(self) -> np.ndarray:
        """(N, L) bearing of each light from each e-puck's heading, radians in [-pi, pi), left positive."""
        dx, dy = self._to_lights()
        angle = pm.atan2_array(dy, dx)
        return (angle - self.pose[:, None, 2] + np.pi) % (2 * np.pi) - np.pi


class _Layout:
    """A world's state columns and extra sensors, shared by all its readings."""

    def __init__(self, spec: ArenaSpec) -> None:
        self.features = feature_names()
        self.index = {name: i for i, name in enumerate(self.features)}
        self.active: list[tuple[Sensor, np.ndarray, np.ndarray]] = []
        self.idle: dict[str, np.ndarray] = {}
        """Sensors with nothing to read in this arena: the (features,) raw values they always report."""
        self.constant: tuple[np.ndarray, np.ndarray] | None = None
        bits_cols, bits = [], []
        for sensor in extra_sensors():
            cols = columns(sensor.feature_names, self.features)
            thresholds = np.array([f.threshold for f in sensor.features])
            if sensor.present is None or sensor.present(spec):
                self.active.append((sensor, cols, thresholds))
            else:
                lows = np.array([f.low for f in sensor.features])
                self.idle[sensor.name] = lows
                bits_cols.extend(cols[lows > thresholds])
                bits.extend([1] * int((lows > thresholds).sum()))
        if bits_cols:
            self.constant = (np.array(bits_cols, np.int64), np.array(bits, np.int8))
        observed = set(PAPER_FEATURES) | {f for sensor, _, _ in self.active for f in sensor.feature_names}
        self.observed = tuple(f for f in self.features if f in observed)
        """The features of the sensors that read something here: what an environment observes."""
        self.sensors = (*PAPER_SENSORS, *extra_sensors())
        self.owner = {f: (sensor.name, k) for sensor in self.sensors for k, f in enumerate(sensor.feature_names)}
        """Feature -> (its sensor, its column in that sensor's raw readings): what ``Readings.raw`` looks up."""


_PAPER_INDEX = {f: i for i, f in enumerate(PAPER_FEATURES)}


class Readings:
    """What the world reports after a step, one row per robot. Rewards are functions of this.

    Read features by name: ``readings.feature("gL")`` is a bit per robot, ``readings.raw("gL")`` its raw value,
    ``readings.sensor("ir")`` all of a sensor's raw values, ``readings.facts`` the privileged truth (pose,
    steps since reset, distances to blue robots and lights). ``state`` holds every bit, its columns named by
    ``features``. The attributes ``ir_raw``, ``ground_raw`` and ``camera_count`` are the paper's sensors' raw
    arrays, kept for rewards written against them.
    """

    __slots__ = ("state", "ir_raw", "ground_raw", "camera_count", "action", "forward", "_world", "_clock",
                 "_layout", "_extra", "_facts")

    def __init__(self, state: np.ndarray, ir_raw: np.ndarray, ground_raw: np.ndarray, camera_count: np.ndarray,
                 action: np.ndarray, forward: np.ndarray, world: World | None = None,
                 extra: dict[str, np.ndarray] | None = None) -> None:
        self.state, self.ir_raw, self.ground_raw, self.camera_count = state, ir_raw, ground_raw, camera_count
        self.action, self.forward, self._world, self._extra = action, forward, world, extra
        self._layout = world.layout if world is not None else None
        self._clock = world._clock if world is not None else 0
        self._facts: Facts | None = None

    @classmethod
    def probe(cls, robots: int = 2) -> Readings:
        """Plain readings of ``robots`` robots in an empty arena, at rest: what a reward is checked on."""
        from lifelong.arenas.spec import ArenaSpec

        world = World(ArenaSpec(name="probe"), robots)
        return world.reset_all(list(range(robots)))

    @property
    def steps(self) -> np.ndarray:
        """(N,) steps since each robot's last reset."""
        return self._clock - self._reset_clock

    @property
    def features(self) -> tuple[str, ...]:
        """Names of ``state``'s columns."""
        return self._layout.features if self._layout is not None else PAPER_FEATURES

    def _column(self, name: str) -> int:
        index = self._layout.index if self._layout is not None else _PAPER_INDEX
        if name not in index:
            raise SensorError(unknown_features_message([name]))
        return index[name]

    def feature(self, name: str) -> np.ndarray:
        """(N,) int8 bit of feature ``name`` for every robot."""
        return self.state[:, self._column(name)]

    def sensor(self, name: str) -> np.ndarray:
        """(N, features) raw readings of sensor ``name``, one column per feature it declares."""
        if name == "ir":
            return self.ir_raw
        if name == "ground":
            return self.ground_raw
        if name == "camera":
            return self.camera_count[:, None].astype(np.float64)
        if self._extra is not None and name in self._extra:
            return self._extra[name]
        if self._layout is not None and name in self._layout.idle:
            return np.broadcast_to(self._layout.idle[name], (len(self.state), len(self._layout.idle[name])))
        known = ", ".join(s.name for s in (self._layout.sensors if self._layout else PAPER_SENSORS))
        raise SensorError(f"no sensor named {name!r} in this world; sensors: {known}")

    def raw(self, name: str) -> np.ndarray:
        """(N,) raw value of feature ``name`` for every robot."""
        if self._layout is not None and name in self._layout.owner:
            sensor, column = self._layout.owner[name]
            return self.sensor(sensor)[:, column]
        self._column(name)
        owner = sensor_of(name)
        return self.sensor(owner.name)[:, owner.feature_names.index(name)]

    def info(self, i: int) -> dict:
        """Robot ``i``'s raw readings, for an environment's ``info``."""
        return {"ir_raw": self.ir_raw[i], "ground_raw": self.ground_raw[i], "camera_count": int(self.camera_count[i]),
                "forward": float(self.forward[i])}

    @property
    def facts(self) -> Facts:
        """Privileged per-robot truth at this step (never part of a policy's input). Read it while the step is
        current (in the reward); readings kept from an earlier step no longer have it."""
        if self._facts is None:
            world, n = self._world, len(self.state)
            if world is None:
                self._facts = Facts(np.zeros((n, 3)), np.zeros(n, np.int64), np.zeros((n, 0, 2)), np.zeros((0, 3)))
            elif world._clock != self._clock:
                raise SensorError("these readings are from an earlier step: the world has moved on since, so their "
                                  "facts are gone. Read readings.facts in the reward, during the step")
            else:
                self._facts = Facts(world.poses.copy(), world.steps, world.blue.copy(), world.geometry.lights)
        return self._facts


class World:
    """``num_robots`` independent copies of ``spec``, stepped together.

    Args:
        spec: the arena.
        num_robots: copies to simulate.
        record_trajectories: keep every robot's (x, y) path since its last reset, for rendering.

    The state's columns are every sensor registered when the world is built (:attr:`features`).
    """

    def __init__(self, spec: ArenaSpec, num_robots: int = 1, record_trajectories: bool = False) -> None:
        if num_robots < 1:
            raise ValueError(f"num_robots must be >= 1, got {num_robots}")
        self.spec = spec
        self.num_robots = num_robots
        self.geometry: Geometry = build_geometry(spec)
        self.robot = spec.robot_spec
        self.radius = self.robot.body.radius
        self._setup_sensors()
        blues = spec.blue_robots
        self.has_blue = bool(blues)
        default_speed = self.robot.blue_robot.speed_factor * self.robot.max_speed
        self.blue_speed = np.array([b.speed or default_speed for b in blues], dtype=np.float64)
        self._starts = free_start_cells(spec)
        self._rngs = [np.random.default_rng(i) for i in range(num_robots)]
        self.poses = np.zeros((num_robots, 3))
        self.blue = np.full((num_robots, len(blues), 2), -10.0)
        self.blue_heading = np.zeros((num_robots, len(blues)))
        self._clock = 0
        """Steps of the whole world; a robot's own count is this minus ``_reset_clock`` (cheaper per step)."""
        self._reset_clock = np.zeros(num_robots, np.int64)
        self._clearance = np.zeros((num_robots, len(blues)))
        self.trajectories: list[list[tuple[float, float]]] | None = (
            [[] for _ in range(num_robots)] if record_trajectories else None)

    def _setup_sensors(self) -> None:
        self.layout = _Layout(self.spec)

    @property
    def steps(self) -> np.ndarray:
        """(N,) steps since each robot's last reset."""
        return self._clock - self._reset_clock

    @property
    def features(self) -> tuple[str, ...]:
        """Names of the state's columns."""
        return self.layout.features

    @property
    def observed_features(self) -> tuple[str, ...]:
        """The state's columns an environment observes: the features of the sensors that read something in
        this arena (a paper arena: the paper's 12; a light sensor only where there are lights)."""
        return self.layout.observed

    def single_observation_space(self, features: int | None = None) -> spaces.Space:
        """What one robot observes: a bit per feature (``features`` of them; default the observed ones)."""
        return spaces.MultiBinary(len(self.observed_features) if features is None else features)

    @property
    def single_action_space(self) -> spaces.Space:
        return spaces.Discrete(len(ACTION_NAMES))

    def ray_distances(self, bearings: Sequence[float], reach: float) -> np.ndarray:
        """(N, len(bearings)) free distance from each robot's body surface along each bearing (radians from its
        heading, left positive) to the nearest wall or obstacle, capped at ``reach`` metres: batched ray casts
        for sensors of one's own (a sonar, a laser scanner)."""
        out = np.empty((self.num_robots, len(bearings)))
        ray_distances(self.poses, np.asarray(bearings, dtype=np.float64), float(reach), self.geometry.segments,
                      self.geometry.discs, out)
        return out

    def reset(self, index: int, seed: int | None = None) -> None:
        """Put robot ``index`` at a random free start (its blue robots elsewhere); ``seed`` reseeds its RNG."""
        if seed is not None:
            self._rngs[index] = np.random.default_rng(seed)
        rng = self._rngs[index]
        x, y = self._starts[rng.integers(len(self._starts))]
        self.poses[index] = (x, y, rng.uniform(-np.pi, np.pi))
        if self.has_blue:
            far = pm.hypot_array(self._starts[:, 0] - x, self._starts[:, 1] - y) > 4 * self.radius
            for k in range(self.blue.shape[1]):
                self.blue[index, k] = self._starts[far][rng.integers(int(far.sum()))]
                self.blue_heading[index, k] = rng.uniform(-np.pi, np.pi)
        self._reset_clock[index] = self._clock
        if self.trajectories is not None:
            self.trajectories[index] = [(float(x), float(y))]

    def get_state(self) -> dict:
        """Everything that decides the world's future given the actions: poses, blue robots, step counts and
        each robot's RNG. With :meth:`set_state` it lets an interrupted training run continue as if never
        stopped."""
        return {"poses": self.poses.copy(), "blue": self.blue.copy(), "blue_heading": self.blue_heading.copy(),
                "steps": self.steps.copy(), "rngs": [rng.bit_generator.state for rng in self._rngs]}

    def set_state(self, state: dict) -> None:
        """Restore what :meth:`get_state` returned, for a world of the same arena and size (a state saved before
        worlds held several blue robots has (N, 2) blue arrays and no step counts; both still restore)."""
        if len(state["rngs"]) != self.num_robots:
            raise ValueError(f"a state of {len(state['rngs'])} robots cannot restore a world of {self.num_robots}")
        blue, heading = np.asarray(state["blue"]), np.asarray(state["blue_heading"])
        if blue.ndim == 2:
            blue, heading = blue[:, None, :], heading[:, None]
        self.poses[:] = state["poses"]
        if self.has_blue:
            self.blue[:], self.blue_heading[:] = blue, heading
        if "steps" in state:
            self._reset_clock[:] = self._clock - np.asarray(state["steps"])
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
        step_bodies(actions, self.poses, self.blue, self.blue_heading, self.blue_speed, CONTROL_PERIOD, width,
                    height, g.boxes, g.discs, forward)
        self._clock += 1
        if self.trajectories is not None:
            for i, traj in enumerate(self.trajectories):
                traj.append((float(self.poses[i, 0]), float(self.poses[i, 1])))
        return self.readings(actions, forward)

    def _steer_blue(self) -> None:
        """A blue robot that sees an obstacle close ahead turns to a fresh random heading, drawn from its own
        robot's RNG so that a robot's world does not depend on how many others share the batch."""
        blue_clearance(self.blue, self.blue_heading, self.poses, self.geometry.segments, self.geometry.discs,
                       BODY_RADIUS, self._clearance)
        blocked = self._clearance < BLUE_PROBE
        if blocked.any():  # rare: skip building the index arrays on the other steps
            for i, k in zip(*np.nonzero(blocked)):
                self.blue_heading[i, k] = self._rngs[i].uniform(-np.pi, np.pi)

    def readings(self, actions: np.ndarray, forward: np.ndarray) -> Readings:
        """Run every sensor on the current poses."""
        g, n, layout = self.geometry, self.num_robots, self.layout
        ir, ground, camera = np.empty((n, 8)), np.empty((n, 3)), np.empty(n, dtype=np.int64)
        width = len(layout.features)
        state = np.empty((n, width), dtype=np.int8) if width == _PAPER_WIDTH else np.zeros((n, width), np.int8)
        sense(self.poses, self.blue, g.segments, g.discs, g.obstacle_segments, g.black_boxes, g.black_discs,
              ir, ground, camera, state)
        extra = None
        if layout.active:
            extra = {}
            for sensor, cols, thresholds in layout.active:
                raw = np.asarray(sensor.compute(self), dtype=np.float64)
                if raw.shape != (n, len(cols)):
                    raise SensorError(f"sensor {sensor.name!r} returned shape {raw.shape}; it must return "
                                      f"(robots, features) = ({n}, {len(cols)})")
                state[:, cols] = raw > thresholds
                extra[sensor.name] = raw
        if layout.constant is not None:
            state[:, layout.constant[0]] = layout.constant[1]
        return Readings(state, ir, ground, camera, actions, forward, self, extra)
