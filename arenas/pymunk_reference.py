"""The arena as a pymunk space: the reference our numba contacts and sensors are held against, and the
benchmark floor."""

from __future__ import annotations

import pymunk
from lifelong.arenas.spec import ArenaSpec, Box


def build_space(spec: ArenaSpec) -> pymunk.Space:
    """Walls as segments, boxes as polygons, discs as circles, all on the static body."""
    space = pymunk.Space()
    static = space.static_body
    w, h = spec.size
    for a, b in [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]:
        space.add(pymunk.Segment(static, a, b, 0.0))
    for o in spec.obstacles:
        if isinstance(o, Box):
            x0, y0, x1, y1 = o.bounds()
            space.add(pymunk.Poly(static, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))
        else:
            space.add(pymunk.Circle(static, o.radius, o.center))
    return space
