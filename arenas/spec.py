"""Arena definitions: a pydantic model validated from TOML files, and their loading.

An arena is data, not code: a user adds one by writing a TOML file and loading it by path. The seven arenas of the
paper ship in ``arenas/data``.
"""

from __future__ import annotations

import functools
import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np
from lifelong.arenas.errors import ArenaError
from lifelong.arenas.files import parse_toml, read_text, validated
from lifelong.arenas.robot_files import EPUCK, RobotSpec, load_robot
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from lifelong.numerics.numpy_math import hypot_array

Point = tuple[float, float]
START_CLEARANCE = 0.02
"""Free gap between the e-puck's body and any wall or obstacle at a start position, metres."""
MAX_SIDE = 20.0
"""The longest side an arena may have, metres: ten times the paper's 2 m arenas (an e-puck is 7 cm across, and
the start grid and overlap checks sample the floor at 2 cm and 5 mm)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Box(_Strict):
    """An axis-aligned rectangle given by its centre and size (x, y), metres."""

    kind: Literal["box"] = "box"
    """Which shape: a box."""
    center: Point
    """Centre (x, y)."""
    size: tuple[PositiveFloat, PositiveFloat]
    """Width and height (x, y)."""

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax)."""
        (cx, cy), (w, h) = self.center, self.size
        return cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance from points to the box (0 inside)."""
        x0, y0, x1, y1 = self.bounds()
        dx = np.maximum(np.maximum(x0 - x, 0.0), x - x1)
        dy = np.maximum(np.maximum(y0 - y, 0.0), y - y1)
        return hypot_array(dx, dy)


class Circle(_Strict):
    """A disc given by its centre and radius, metres."""

    kind: Literal["circle"] = "circle"
    """Which shape: a disc."""
    center: Point
    """Centre (x, y)."""
    radius: PositiveFloat
    """Radius."""

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax)."""
        (cx, cy), r = self.center, self.radius
        return cx - r, cy - r, cx + r, cy + r

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance from points to the disc (0 inside)."""
        return np.maximum(hypot_array(x - self.center[0], y - self.center[1]) - self.radius, 0.0)


Shape = Annotated[Union[Box, Circle], Field(discriminator="kind")]


class BlueRobot(_Strict):
    """The randomly moving blue robot: drives straight, turns to a random new heading at an obstacle."""

    speed: PositiveFloat | None = None
    """m/s; default the robot file's `blue_robot.speed_factor` times the robot's top speed (half, for the
    e-puck)."""


class Light(_Strict):
    """A light source (a beacon) on the floor: seen by the light sensor along a clear line of sight, brighter
    when closer. It is no obstacle: robots drive over it."""

    center: Point
    """Where it stands (x, y)."""
    intensity: float = Field(1.0, gt=0.0, le=1.0)
    """Brightness at the source, in (0, 1]; the light sensor reads ``intensity / (1 + (d / 0.5 m)^2)``."""


LIGHT_RADIUS = 0.02
"""Drawn size of a light, and the least distance between two lights, metres."""


class ArenaSpec(_Strict):
    """A walled rectangular arena with obstacles, black floor regions, blue robots and lights.

    ``blue_robot`` is one table (``[blue_robot]``, the paper's arenas) or several (``[[blue_robot]]``); use
    :attr:`blue_robots` to read them as a tuple either way. Both forms round-trip unchanged through
    :func:`arena_to_dict`, so arenas stored before several were allowed keep their definitions.
    """

    name: str = Field(min_length=1)
    """The arena's name: what tasks and commands call it."""
    description: str = ""
    """One line for people."""
    size: tuple[Annotated[float, Field(gt=0, le=MAX_SIDE)], Annotated[float, Field(gt=0, le=MAX_SIDE)]] = (2.0, 2.0)
    """Width and height of the walled floor (x, y); at most 20 m a side."""
    obstacles: tuple[Shape, ...] = ()
    """Boxes and discs the robots collide with and the IR or lidar sees (`[[obstacles]]`, each with `kind`)."""
    black_regions: tuple[Shape, ...] = ()
    """Boxes and discs of black floor, seen by the ground (reflectance) sensors; no obstacle."""
    blue_robot: BlueRobot | tuple[BlueRobot, ...] | None = None
    """The randomly moving blue robot(s): `[blue_robot]` for one, `[[blue_robot]]` for several; none if absent."""
    lights: tuple[Light, ...] | None = None
    """Light sources (`[[lights]]`) for the light sensor; none if absent."""
    robot: str | None = None
    """The robot that drives here, by name (:mod:`lifelong.arenas.robot_files`); None: the e-puck. Blue robots are
    robots of the same kind."""

    @property
    def robot_spec(self) -> RobotSpec:
        return load_robot(self.robot)

    @property
    def robot_name(self) -> str:
        return self.robot or EPUCK

    @property
    def blue_robots(self) -> tuple[BlueRobot, ...]:
        if self.blue_robot is None:
            return ()
        return self.blue_robot if isinstance(self.blue_robot, tuple) else (self.blue_robot,)

    @model_validator(mode="after")
    def _check_geometry(self) -> ArenaSpec:
        width, height = self.size
        if self.robot is not None:
            try:
                body = load_robot(self.robot).body.radius
            except ArenaError as exc:
                raise ValueError(f"robot: {exc}") from None
            if min(width, height) < 2 * (body + START_CLEARANCE):
                raise ValueError(f"size: {width} x {height} m is too small for the {self.robot} (a disc of "
                                 f"radius {body} m needs at least {2 * (body + START_CLEARANCE):.3f} m each way)")
        for i, shape in enumerate(self.obstacles):
            x0, y0, x1, y1 = shape.bounds()
            if x0 < 0 or y0 < 0 or x1 > width or y1 > height:
                raise ValueError(f"obstacles[{i}] lies outside the {width} x {height} m walls")
        bounds = np.array([shape.bounds() for shape in self.obstacles]).reshape(-1, 4)
        for i, a in enumerate(self.obstacles):  # only pairs whose boxes meet can overlap
            (x0, y0, x1, y1), later = bounds[i], bounds[i + 1:]
            meet = (later[:, 0] < x1) & (x0 < later[:, 2]) & (later[:, 1] < y1) & (y0 < later[:, 3])
            for j in i + 1 + np.flatnonzero(meet):
                if _overlap(a, self.obstacles[j]):
                    raise ValueError(f"obstacles[{i}] and obstacles[{j}] overlap")
        if isinstance(self.blue_robot, tuple) and not self.blue_robot:
            raise ValueError("blue_robot: an empty list; leave the field out for an arena without blue robots")
        self._check_lights()
        if not free_start_cells(self).any():
            raise ValueError(f"no free space for a start of the {self.robot_name} (radius "
                             f"{self.robot_spec.body.radius} m): every place is in or near an obstacle or on black")
        return self

    def _check_lights(self) -> None:
        width, height = self.size
        lights = self.lights or ()
        for i, light in enumerate(lights):
            x, y = light.center
            if not (LIGHT_RADIUS <= x <= width - LIGHT_RADIUS and LIGHT_RADIUS <= y <= height - LIGHT_RADIUS):
                raise ValueError(f"lights[{i}] at ({x}, {y}) lies outside the {width} x {height} m walls")
            for j, shape in enumerate(self.obstacles):
                if shape.distance(np.array(x), np.array(y)) < LIGHT_RADIUS:
                    raise ValueError(f"lights[{i}] at ({x}, {y}) overlaps obstacles[{j}]; a light must be "
                                     "reachable, so move it clear of the obstacle")
            for j in range(i):
                if math.dist(light.center, lights[j].center) < 2 * LIGHT_RADIUS:
                    raise ValueError(f"lights[{i}] and lights[{j}] overlap")


def _overlap(a: Shape, b: Shape) -> bool:
    """Whether two obstacle shapes intersect (sampled where their boundary boxes meet, at 5 mm, or coarser
    where that would take more than a million points)."""
    ax0, ay0, ax1, ay1 = a.bounds()
    bx0, by0, bx1, by1 = b.bounds()
    if ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0:
        return False
    x0, y0, x1, y1 = max(ax0, bx0), max(ay0, by0), min(ax1, bx1), min(ay1, by1)
    step = max(0.005, math.sqrt((x1 - x0) * (y1 - y0) / 1e6))
    xs, ys = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return bool(((a.distance(xs, ys) == 0) & (b.distance(xs, ys) == 0)).any())


def free_start_cells(spec: ArenaSpec, resolution: float = 0.02) -> np.ndarray:
    """Grid centres (k, 2) where the arena's robot can start, whatever its heading: clear of walls and obstacles,
    and neither its centre nor any downward sensor on black."""
    width, height = spec.size
    robot = spec.robot_spec
    margin = robot.body.radius + START_CLEARANCE
    gx = np.arange(margin, width - margin + 1e-9, resolution)
    gy = np.arange(margin, height - margin + 1e-9, resolution)
    ok = np.ones((len(gy), len(gx)), dtype=bool)
    downward = robot.sensor("ground") or robot.sensor("reflectance")
    # any heading: keep the sensor circle off black
    reach = float(hypot_array(*np.array(downward.offsets).T).max()) if downward is not None else 0.0
    for shapes, clearance in ((spec.obstacles, margin), (spec.black_regions, reach)):
        for shape in shapes:  # only the cells near a shape can be too near it: its box widened by the clearance
            x0, y0, x1, y1 = shape.bounds()
            i0, i1 = np.searchsorted(gx, x0 - clearance, "left"), np.searchsorted(gx, x1 + clearance, "right")
            j0, j1 = np.searchsorted(gy, y0 - clearance, "left"), np.searchsorted(gy, y1 + clearance, "right")
            xs, ys = np.meshgrid(gx[i0:i1], gy[j0:j1])
            ok[j0:j1, i0:i1] &= shape.distance(xs, ys) > clearance
    xs, ys = np.meshgrid(gx, gy)
    return np.stack([xs[ok], ys[ok]], axis=1)


_REGISTERED: dict[str, ArenaSpec] = {}


def register_arena(arena: str | Path | ArenaSpec, name: str | None = None) -> ArenaSpec:
    """Make an arena loadable by name (``--arena NAME``, ``arena = "NAME"`` in a task file), as the built-in ones
    are: a plugin calls this for the arena files it ships. ``name`` defaults to the arena's own.

    Raises:
        ArenaError: the file is invalid, or the name is a built-in arena's or another arena's.
    """
    spec = arena if isinstance(arena, ArenaSpec) else load_arena(arena)
    name = name or spec.name
    if name in builtin_arena_names():
        raise ArenaError(f"arena name {name!r} is a built-in arena's; give yours another name")
    if name in _REGISTERED and _REGISTERED[name] != spec:
        raise ArenaError(f"another arena is already registered as {name!r}; give this one another name")
    _REGISTERED[name] = spec
    return spec


def arena_names() -> list[str]:
    """Every arena loadable by name: the built-in ones, then those registered by plugins."""
    return builtin_arena_names() + sorted(_REGISTERED)


def builtin_arena_names() -> list[str]:
    """Names of the arenas shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files("lifelong.arenas.data").iterdir() if p.name.endswith(".toml"))


def load_arena(name_or_path: str | Path) -> ArenaSpec:
    """Load an arena by name (built-in, ``Test_Arena_4``, or registered by a plugin) or any arena file by path.

    Raises:
        ArenaError: the file is missing, is not TOML, or fails validation (the message names the field).
    """
    path = Path(name_or_path)
    if str(name_or_path) in _REGISTERED:
        return _REGISTERED[str(name_or_path)]
    if path.suffix != ".toml" and not path.exists():
        if str(name_or_path) not in builtin_arena_names():
            raise ArenaError(f"unknown arena {name_or_path!r}: use one of {', '.join(arena_names())} "
                             "or the path of an arena .toml file (a plugin's arenas need its --plugin)")
        return _builtin_arena(str(name_or_path))
    text = read_text(path, "arena")
    return parse_arena(text, source=str(path))


@functools.cache
def _builtin_arena(name: str) -> ArenaSpec:
    """A built-in arena, parsed once a process (its spec is frozen): the built-in tasks name the same few arenas
    72 times, and each parse checks the geometry again (0.5 s of every ``lifelong report``)."""
    return parse_arena(resources.files("lifelong.arenas.data").joinpath(f"{name}.toml").read_text(),
                       source=f"built-in arena {name}")


def parse_arena(text: str, source: str = "<arena>") -> ArenaSpec:
    """Validate TOML text into an :class:`ArenaSpec`; errors name ``source``, the field and the problem."""
    return arena_from_dict(parse_toml(text, source), source)


def arena_from_dict(data: dict, source: str = "<arena>") -> ArenaSpec:
    """Validate a plain dict (a parsed file, or a definition stored in the knowledge base)."""
    return validated(ArenaSpec, data, source, SHAPE_TAGS)


SHAPE_TAGS = frozenset({"box", "circle"})
"""The tags of the obstacle and floor shapes, which pydantic puts in a field's path."""


def arena_to_dict(spec: ArenaSpec) -> dict:
    """A JSON-ready dict that :func:`arena_from_dict` turns back into the same spec."""
    return spec.model_dump(mode="json", exclude_none=True)

