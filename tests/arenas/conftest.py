import numpy as np
import pytest
from lifelong.arenas import ArenaSpec, World
from lifelong.arenas.spec import Box, Circle


def readings_at(spec: ArenaSpec, x: float, y: float, heading: float, blue: tuple[float, float] | None = None):
    """Readings of one robot placed by hand."""
    world = World(spec, 1)
    world.reset_all([0])
    world.poses[0] = (x, y, heading)
    if blue is not None:
        world.blue[0] = blue
    return world.readings(np.array([-1]), np.zeros(1))


@pytest.fixture
def empty() -> ArenaSpec:
    return ArenaSpec(name="empty")


@pytest.fixture
def make_spec():
    def make(**kw) -> ArenaSpec:
        return ArenaSpec(name="t", **kw)
    return make


__all__ = ["Box", "Circle", "readings_at"]
