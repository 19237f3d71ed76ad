"""Robots are data, like arenas: a TOML file holds a robot's body, drive limits, control period, actions and the
sensors it carries, validated here by pydantic.

Two files ship in ``arenas/data/robots``: the paper's ``e-puck`` (every arena's robot unless the arena names
another; :mod:`lifelong.arenas.epuck_body` reads its constants from its file) and the ``turtlebot3-burger``. A plugin
adds one with :func:`register_robot`. The e-puck runs in :class:`lifelong.arenas.world.World`, whose fused kernel
is the e-puck's own; every other robot runs in :class:`lifelong.arenas.robot_world.RobotWorld`, which simulates
the sensor types a robot of your own may carry: ``lidar``, ``camera_bins``, ``reflectance`` and ``light``.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np
from lifelong.arenas.errors import ArenaError
from lifelong.arenas.files import parse_toml, read_text, validated
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt, model_validator

EPUCK = "e-puck"
"""The default robot: the paper's, and every arena's that names none."""
Offset = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Body(_Strict):
    """A disc-shaped differential-drive body, metres."""

    radius: PositiveFloat
    """Radius of the body's enclosing disc."""
    wheel_radius: PositiveFloat
    """Wheel radius."""
    axle_length: PositiveFloat
    """Distance between the wheels."""


class Drive(_Strict):
    """Drive limits: the top wheel speed (rad/s), or the top forward speed (m/s) and turn rate (rad/s)."""

    max_wheel_speed: PositiveFloat | None = None
    """Top wheel speed (rad/s): top forward speed and turn rate follow from the body."""
    max_speed: PositiveFloat | None = None
    """Top forward speed (m/s), with `max_turn_rate`, instead of `max_wheel_speed`."""
    max_turn_rate: PositiveFloat | None = None
    """Top turn rate in place (rad/s)."""
    control_period: PositiveFloat
    """Seconds one action is held."""

    @model_validator(mode="after")
    def _limits(self) -> Drive:
        if self.max_wheel_speed is None and (self.max_speed is None or self.max_turn_rate is None):
            raise ValueError("give max_wheel_speed (rad/s), or both max_speed (m/s) and max_turn_rate (rad/s)")
        return self


class DiscreteActions(_Strict):
    """Named actions, each a fraction of the top forward speed and of the top turn rate (left positive)."""

    kind: Literal["discrete"]
    """Actions from a fixed set."""
    names: tuple[str, ...] = Field(min_length=2)
    """The actions' names, in the policy's output order."""
    speed: tuple[Annotated[float, Field(ge=-1, le=1)], ...]
    """Each action's forward speed, a fraction of the top speed in [-1, 1]."""
    turn: tuple[Annotated[float, Field(ge=-1, le=1)], ...]
    """Each action's turn rate, a fraction of the top turn rate in [-1, 1] (left positive)."""

    @model_validator(mode="after")
    def _lengths(self) -> DiscreteActions:
        if not len(self.names) == len(self.speed) == len(self.turn):
            raise ValueError(f"names, speed and turn must have one entry per action, got {len(self.names)}, "
                             f"{len(self.speed)} and {len(self.turn)}")
        if len(set(self.names)) != len(self.names):
            raise ValueError("two actions share a name")
        return self


class ContinuousActions(_Strict):
    """(v, w) as fractions of the drive limits: a policy acts in [-1, 1] x [-1, 1]."""

    kind: Literal["continuous"]
    """Actions (v, w) in [-1, 1]², fractions of the top speed and turn rate."""


Actions = Annotated[Union[DiscreteActions, ContinuousActions], Field(discriminator="kind")]


class Ir(_Strict):
    """IR proximity sensors: a bit each, on when an obstacle, a wall or a blue robot lies within ``range`` of
    the body along the sensor's bearing (the e-puck's model: raw falls from ``max_raw`` at contact to 0 at
    ``range``, and the bit is raw > ``threshold``)."""

    type: Literal["ir"]
    """IR proximity sensors."""
    names: tuple[str, ...]
    """Feature names, one per sensor."""
    bearings: tuple[float, ...]
    """Each sensor's bearing from the heading (rad, left positive)."""
    range: PositiveFloat
    """Reach beyond the body (m)."""
    max_raw: PositiveFloat
    """Raw reading at contact."""
    threshold: float
    """Raw reading above which the feature is 1."""


class Ground(_Strict):
    """Ground sensors: a bit each, 1 when its raw reading (``black_raw`` on black floor, ``white_raw`` on
    white) is above ``threshold``."""

    type: Literal["ground"]
    """Ground sensors in bits."""
    names: tuple[str, ...]
    """Feature names, one per sensor."""
    offsets: tuple[Offset, ...]
    """Each sensor's (forward, left) offset from the centre (m)."""
    black_raw: float
    """Raw reading on black."""
    white_raw: float
    """Raw reading on white."""
    threshold: float
    """Raw reading above which the feature is 1 (black)."""


class Camera(_Strict):
    """A camera read as one bit: a blue robot recognised (at least ``min_pixels`` of it in view)."""

    type: Literal["camera"]
    """A camera in one bit."""
    names: tuple[str, ...]
    """The feature's name (one)."""
    fov: Annotated[float, Field(gt=0, lt=math.pi)]
    """Field of view (rad)."""
    width: PositiveInt
    """Image width (pixels)."""
    height: PositiveInt
    """Image height (pixels)."""
    min_pixels: PositiveInt
    """Blue pixels needed to recognise the blue robot."""


class Lidar(_Strict):
    """A planar range sensor: ``beams`` rays from the centre, read as ``sectors`` features (``l00``...), each its
    nearest beam's range normalized to [0, 1] between ``min_range`` and ``max_range``. A lidar scans all around;
    with ``fov``, the rays fan out ahead (a forward sonar of 5 beams over 90 degrees is ``beams = 5``,
    ``sectors = 5``, ``fov = 1.5708``)."""

    type: Literal["lidar"]
    """A planar range sensor."""
    beams: PositiveInt
    """Rays per scan: evenly spaced over 360 degrees (beam 0 ahead, counter-clockwise), or over `fov`."""
    fov: float | None = Field(default=None, gt=0, lt=6.283185307179586)
    """Field of view in radians, centred ahead: the rays span it from right to left, its edges included (one
    beam: straight ahead). None: all around."""
    sectors: PositiveInt
    """Features (`l00`, `l01`...): each the nearest beam's range in its sector."""
    min_range: float = Field(ge=0)
    """Range read as 0 (m)."""
    max_range: PositiveFloat
    """Range read as 1, and the farthest it sees (m)."""
    prefix: str = Field("l", pattern=r"^[A-Za-z][A-Za-z_]{0,15}$")
    """Its features' names: `l00`, `l01`... (a second range sensor, a sonar beside a lidar, takes another)."""

    @model_validator(mode="after")
    def _check(self) -> Lidar:
        if self.beams % self.sectors:
            raise ValueError(f"beams ({self.beams}) must be a multiple of sectors ({self.sectors}), so that every "
                             "sector holds the same number of beams")
        if self.sectors > 100:
            raise ValueError(f"at most 100 sectors (features l00..l99), got {self.sectors}")
        if not self.min_range < self.max_range:
            raise ValueError(f"min_range ({self.min_range}) must be below max_range ({self.max_range})")
        return self

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"{self.prefix}{k:02d}" for k in range(self.sectors))

    def angles(self) -> np.ndarray:
        """Each beam's direction, radians left of the heading."""
        if self.fov is None:
            return np.arange(self.beams) * (2.0 * np.pi / self.beams)
        if self.beams == 1:
            return np.zeros(1)
        return -self.fov / 2 + np.arange(self.beams) * (self.fov / (self.beams - 1))


class CameraBins(_Strict):
    """A forward camera read as ``bins`` horizontal bins (``c0``... left to right): the share of each bin that a
    recognised blue robot covers."""

    type: Literal["camera_bins"]
    """A forward camera in bins."""
    fov: Annotated[float, Field(gt=0, lt=math.pi)]
    """Field of view (rad)."""
    bins: Annotated[int, Field(ge=1, le=64)]
    """Features (`c0`... left to right): the share of each bin a blue robot covers."""
    width: PositiveInt
    """Image width (pixels)."""
    min_pixels: PositiveInt
    """Blue pixels needed to recognise a blue robot."""
    prefix: str = Field("c", pattern=r"^[A-Za-z][A-Za-z_]{0,15}$")
    """Its features' names: `c0`, `c1`... (a second camera takes another)."""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"{self.prefix}{k}" for k in range(self.bins))


class Reflectance(_Strict):
    """Downward reflectance sensors: 1 on black floor, 0 on white."""

    type: Literal["reflectance"]
    """Downward sensors: 1 on black."""
    names: tuple[str, ...] = Field(min_length=1)
    """Feature names, one per sensor."""
    offsets: tuple[Offset, ...]
    """Each sensor's (forward, left) offset from the centre (m), inside the body."""


class LightSensor(_Strict):
    """Three sectors (left, front within 30 degrees, right), each the brightest light in clear line of sight."""

    type: Literal["light"]
    """Three light sectors."""
    names: tuple[str, str, str] = ("lL", "lF", "lR")
    """The three features' names (left, front, right)."""


SensorSpec = Annotated[Union[Ir, Ground, Camera, Lidar, CameraBins, Reflectance, LightSensor],
                       Field(discriminator="type")]
EPUCK_KERNEL = ("ir", "ground", "camera")
"""Sensor types the e-puck's fused kernel simulates (on another robot, :class:`RobotWorld` does)."""


class BlueRobotDrive(_Strict):
    """How the blue robot, a robot of the same kind, drives."""

    speed_factor: Annotated[float, Field(gt=0, le=1)] = 0.5
    """Its speed, a fraction of the robot's top speed."""
    probe: PositiveFloat | None = None
    """It picks a new heading when an obstacle is this close ahead of its body (m); default the body's radius
    (:attr:`RobotSpec.blue_probe`)."""


class RobotSpec(_Strict):
    """A robot file, validated."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")
    """The robot's name: what an arena's `robot` says."""
    description: str = ""
    """One line for people."""
    body: Body
    """Its body."""
    drive: Drive
    """Its drive limits and control period."""
    actions: Actions
    """Its action space (`kind` discrete or continuous)."""
    sensors: tuple[SensorSpec, ...] = Field(min_length=1)
    """Its sensors (`[[sensors]]`, each with `type`); several of one type read under their own feature names."""
    blue_robot: BlueRobotDrive = BlueRobotDrive()
    """How blue robots of its kind drive, where an arena has them (a robot without a camera may leave it out)."""

    @model_validator(mode="after")
    def _check(self) -> RobotSpec:
        names = [n for s in self.sensors for n in s.names]
        doubled = sorted({n for n in names if names.count(n) > 1})
        if doubled:
            raise ValueError(f"sensors: feature name(s) {', '.join(doubled)} appear twice")
        for i, s in enumerate(self.sensors):
            if isinstance(s, Ground | Reflectance) and len(s.offsets) != len(s.names):
                raise ValueError(f"sensors.{i}: {len(s.names)} names but {len(s.offsets)} offsets")
            if isinstance(s, Ir) and len(s.bearings) != len(s.names):
                raise ValueError(f"sensors.{i}: {len(s.names)} names but {len(s.bearings)} bearings")
            if isinstance(s, Ground | Reflectance) and any(math.hypot(*o) > self.body.radius for o in s.offsets):
                raise ValueError(f"sensors.{i}: a downward sensor lies outside the body (radius "
                                 f"{self.body.radius} m)")
        kernel = [s.type for s in self.sensors if s.type in EPUCK_KERNEL]
        if self.name == EPUCK and len(set(kernel)) != len(kernel):
            raise ValueError("sensors: the e-puck's kernel simulates one ir, one ground and one camera sensor")
        return self

    @property
    def max_speed(self) -> float:
        """Top forward speed, m/s."""
        if self.drive.max_speed is not None:
            return self.drive.max_speed
        return self.drive.max_wheel_speed * self.body.wheel_radius

    @property
    def max_turn_rate(self) -> float:
        """Top turn rate in place, rad/s."""
        if self.drive.max_turn_rate is not None:
            return self.drive.max_turn_rate
        return 2.0 * self.max_speed / self.body.axle_length

    @property
    def max_step(self) -> float:
        """Largest forward displacement in one control period, metres."""
        return self.max_speed * self.drive.control_period

    @property
    def blue_probe(self) -> float:
        """How close ahead of its body an obstacle turns a blue robot of this kind, m."""
        return self.blue_robot.probe if self.blue_robot.probe is not None else self.body.radius

    @property
    def epuck_world(self) -> bool:
        """Whether :class:`lifelong.arenas.world.World` simulates this robot: the e-puck's own kernels, which read
        the sensor registry (its IR, ground and camera, and every registered plugin sensor); any other robot
        is a :class:`lifelong.arenas.robot_world.RobotWorld` of the sensors its file declares."""
        return self.name == EPUCK

    @property
    def continuous(self) -> bool:
        return self.actions.kind == "continuous"

    @property
    def features(self) -> tuple[str, ...]:
        """Every feature the robot's sensors provide, in sensor order (its representation #1)."""
        return tuple(n for s in self.sensors for n in s.names)

    def sensor(self, kind: str):
        """The robot's (first) sensor of type ``kind``, or None."""
        return next((s for s in self.sensors if s.type == kind), None)

    def sensor_of(self, feature: str):
        """The sensor that provides ``feature``, or None."""
        return next((s for s in self.sensors if feature in s.names), None)


_REGISTERED: dict[str, RobotSpec] = {}


def builtin_robot_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("lifelong.arenas.data.robots").iterdir()
                  if p.name.endswith(".toml"))


def robot_names() -> list[str]:
    """Every robot loadable by name: the built-in ones, then those registered by plugins."""
    return builtin_robot_names() + sorted(_REGISTERED)


def builtin_robot_file(name: str) -> Path:
    return Path(str(resources.files("lifelong.arenas.data.robots").joinpath(f"{name}.toml")))


_CACHE: dict[str, RobotSpec] = {}


def load_robot(name_or_path: str | Path | None = None) -> RobotSpec:
    """A robot by name (built-in or registered; None: the e-puck) or any robot file by path.

    Raises:
        ArenaError: unknown name, missing or unreadable file, bad TOML, or a field that fails validation (the
            message names the file and the field).
    """
    key = EPUCK if name_or_path is None else str(name_or_path)
    if key in _REGISTERED:
        return _REGISTERED[key]
    if key in _CACHE:
        return _CACHE[key]
    path = Path(key)
    if path.suffix != ".toml" and not path.exists():
        if key not in builtin_robot_names():
            raise ArenaError(f"unknown robot {key!r}: use one of {', '.join(robot_names())} or the path of a "
                             "robot .toml file (a plugin's robots need its --plugin)")
        path, source = builtin_robot_file(key), f"built-in robot {key}"
    else:
        source = str(path)
    spec = parse_robot(read_text(path, "robot"), source)
    if spec.name == EPUCK and path != builtin_robot_file(EPUCK):
        raise ArenaError(f"{source}: name: {EPUCK!r} is the built-in robot's; give yours another name")
    if key in builtin_robot_names():
        _CACHE[key] = spec
    return spec


def parse_robot(text: str, source: str = "<robot>") -> RobotSpec:
    """Validate TOML text into a :class:`RobotSpec`; errors name ``source``, the field and the problem."""
    return validated(RobotSpec, parse_toml(text, source), source, KIND_TAGS, tag_field="type")


KIND_TAGS = frozenset({"discrete", "continuous", "ir", "ground", "camera", "lidar", "camera_bins", "reflectance",
                       "light"})
"""The tags of the actions and sensor unions, which pydantic puts in a field's path."""


def register_robot(robot: str | Path | RobotSpec) -> RobotSpec:
    """Make a robot loadable by name (``robot = "NAME"`` in an arena file, ``--robot NAME``), as the built-in
    ones are: a plugin calls this for the robot files it ships.

    Raises:
        ArenaError: the file is invalid, or its name is a built-in robot's or another robot's.
    """
    spec = robot if isinstance(robot, RobotSpec) else load_robot(Path(robot))
    if spec.name in builtin_robot_names():
        raise ArenaError(f"robot name {spec.name!r} is a built-in robot's; give yours another name")
    if spec.name in _REGISTERED and _REGISTERED[spec.name] != spec:
        raise ArenaError(f"another robot is already registered as {spec.name!r}; give this one another name")
    _REGISTERED[spec.name] = spec
    return spec
