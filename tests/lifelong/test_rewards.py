"""The built-in rewards run as numba loops; they must return what their numpy definitions do, bit for bit, so
that stored evaluations and experiments stay comparable across the change."""

import numpy as np
import pytest
from lifelong.arenas import World, load_arena

from lifelong import rewards


def _numpy(name: str, readings) -> np.ndarray:
    failure = {"avoid_obstacles": rewards.obstacle_failure, "follow_blue": rewards.lost_failure,
               "avoid_black": rewards.black_failure}[name]
    return rewards.shaped(rewards.progress(readings), failure(readings))


@pytest.mark.parametrize("name", ["avoid_obstacles", "follow_blue", "avoid_black"])
def test_builtin_rewards_equal_their_numpy_definition(name):
    world = World(load_arena("Test_Arena_4"), 64)
    readings = world.reset_all(list(range(64)))
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(300):
        readings = world.step(rng.choice(3, 64, p=[0.2, 0.6, 0.2]))
        got = getattr(rewards, name)(readings)
        np.testing.assert_array_equal(got, _numpy(name, readings))
        seen.append(got)
    seen = np.concatenate(seen)
    assert len(np.unique(seen)) > 10, "the walk should reach failing, satisfied and in-between readings"


def test_builtin_rewards_on_edge_readings():
    """Pushing backwards (negative forward), past a full step, every IR at its maximum, all ground on black."""
    world = World(load_arena("Test_Arena_4"), 4)
    readings = world.reset_all([0, 1, 2, 3])
    readings.forward[:] = [-0.01, 0.0, 1.0, 1e-4]
    readings.ir_raw[0] = 2000.0
    readings.ground_raw[1] = 1000.0
    readings.camera_count[:] = [0, 1, 0, 2]
    for name in ("avoid_obstacles", "follow_blue", "avoid_black"):
        np.testing.assert_array_equal(getattr(rewards, name)(readings), _numpy(name, readings))
