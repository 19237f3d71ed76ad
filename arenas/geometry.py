"""An arena flattened into numpy arrays: what the sensor kernels and the renderer read.

Boxes become four wall-like segments; discs stay discs. Built once per arena, shared by every robot in it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from lifelong.arenas.spec import ArenaSpec, Box


class Geometry(NamedTuple):
    """Arrays describing everything a ray or a ground sensor can meet."""

    segments: np.ndarray
    """(S, 4) x0 y0 x1 y1 of walls and box edges."""
    discs: np.ndarray
    """(D, 3) cx cy r of disc obstacles."""
    obstacle_segments: np.ndarray
    """(S', 4) box edges only: what can block the camera's line of sight inside the walls."""
    boxes: np.ndarray
    """(O, 4) xmin ymin xmax ymax of box obstacles (for contacts)."""
    black_boxes: np.ndarray
    """(B, 4) xmin ymin xmax ymax."""
    black_discs: np.ndarray
    """(K, 3) cx cy r."""
    lights: np.ndarray
    """(L, 3) x y intensity of the light sources."""


def _box_edges(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def build_geometry(spec: ArenaSpec) -> Geometry:
    """Flatten ``spec`` into :class:`Geometry` arrays."""
    width, height = spec.size
    walls = _box_edges(0.0, 0.0, width, height)
    edges = [e for o in spec.obstacles if isinstance(o, Box) for e in _box_edges(*o.bounds())]
    discs = [[*o.center, o.radius] for o in spec.obstacles if not isinstance(o, Box)]
    black_boxes = [list(r.bounds()) for r in spec.black_regions if isinstance(r, Box)]
    black_discs = [[*r.center, r.radius] for r in spec.black_regions if not isinstance(r, Box)]

    def arr(rows: list[list[float]], width_: int) -> np.ndarray:
        return np.array(rows, dtype=np.float64).reshape(-1, width_)

    boxes = [list(o.bounds()) for o in spec.obstacles if isinstance(o, Box)]
    lights = [[*light.center, light.intensity] for light in spec.lights or ()]
    return Geometry(arr(walls + edges, 4), arr(discs, 3), arr(edges, 4), arr(boxes, 4), arr(black_boxes, 4),
                    arr(black_discs, 3), arr(lights, 3))
