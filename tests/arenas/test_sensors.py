import math

import numpy as np
import pymunk
import pytest
from lifelong.arenas import World, load_arena
from lifelong.arenas.epuck_body import BODY_RADIUS, FEATURES, IR_BEARINGS, IR_RANGE
from lifelong.arenas.pymunk_reference import build_space
from lifelong.arenas.spec import BlueRobot, Box, Circle

from tests.arenas.conftest import readings_at


def fired(state: np.ndarray) -> set[str]:
    return {name for name, bit in zip(FEATURES, state) if bit}


def test_wall_3cm_ahead_fires_front_sensors_only(empty):
    # facing the east wall (x = 2) with the body's front 3 cm from it
    r = readings_at(empty, 2.0 - BODY_RADIUS - 0.03, 1.0, 0.0)
    assert fired(r.state[0]) == {"pFR", "pFL"}


def test_black_under_left_ground_sensor_fires_gl_only(make_spec):
    # heading north: the left ground sensor sits at x - 0.010, y + 0.030
    spec = make_spec(black_regions=[Box(center=(0.4, 1.0), size=(0.2, 0.6))])
    r = readings_at(spec, 0.5 + 0.005, 0.9, math.pi / 2)
    assert fired(r.state[0]) == {"gL"}
    assert r.ground_raw[0, 0] > 300 >= r.ground_raw[0, 1]


def test_blue_robot_in_view_is_seen_and_hidden_behind_obstacle_is_not(make_spec):
    open_spec = make_spec(blue_robot=BlueRobot())
    assert readings_at(open_spec, 0.5, 1.0, 0.0, blue=(1.0, 1.0)).state[0, 11] == 1
    assert readings_at(open_spec, 0.5, 1.0, math.pi, blue=(1.0, 1.0)).state[0, 11] == 0  # behind the camera
    assert readings_at(open_spec, 0.2, 1.0, 0.0, blue=(1.8, 1.0)).state[0, 11] == 0  # too far to recognise
    hidden = make_spec(blue_robot=BlueRobot(), obstacles=[Box(center=(0.75, 1.0), size=(0.1, 0.3))])
    assert readings_at(hidden, 0.5, 1.0, 0.0, blue=(1.0, 1.0)).state[0, 11] == 0


def _pymunk_ir(spec, x, y, heading) -> np.ndarray:
    """Reference IR distances from pymunk's own segment queries on the same geometry."""
    space = build_space(spec)
    out = np.zeros(8)
    for s, bearing in enumerate(IR_BEARINGS):
        a = heading + bearing
        start = (x + BODY_RADIUS * math.cos(a), y + BODY_RADIUS * math.sin(a))
        end = (start[0] + IR_RANGE * math.cos(a), start[1] + IR_RANGE * math.sin(a))
        hit = space.segment_query_first(start, end, 0.0, pymunk.ShapeFilter())
        out[s] = hit.alpha * IR_RANGE if hit else IR_RANGE
    return out


def test_ir_distances_agree_with_pymunk_queries():
    spec = load_arena("Training_Arena_1")
    world = World(spec, 1)
    world.reset_all([3])
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(400):
        world.step(np.array([rng.choice(3, p=[0.2, 0.6, 0.2])]))
        x, y, th = world.poses[0]
        ours = world.readings(np.array([-1]), np.zeros(1)).ir_raw[0]
        ours_d = IR_RANGE * (1 - ours / 2000)
        ref = _pymunk_ir(spec, x, y, th)
        inside = ours < 2000  # pymunk cannot see a shape the ray starts in
        np.testing.assert_allclose(ours_d[inside], ref[inside], atol=1e-6)
        checked += int((ref < IR_RANGE).sum())
    assert checked > 50, "the walk should meet obstacles"


@pytest.mark.parametrize("x", [0.5, 1.5])
def test_disc_obstacle_is_seen_by_ir(make_spec, x):
    spec = make_spec(obstacles=[Circle(center=(1.0, 1.0), radius=0.1)])
    heading = 0.0 if x < 1 else math.pi
    gap = 0.02
    r = readings_at(spec, 1.0 + (-1 if x < 1 else 1) * (0.1 + BODY_RADIUS + gap), 1.0, heading)
    assert {"pFR", "pFL"} <= fired(r.state[0])


@pytest.mark.slow
def test_editing_a_robot_constant_recompiles_the_kernels(tmp_path):
    """numba freezes the e-puck's constants (robot.py, from its robot file) into the cached sensor kernels;
    arenas.kernel_cache must notice an edit of the file."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    # a copy of the import root, on PYTHONPATH before ours, with its kernel cache (copytree keeps the sources'
    # times, which numba's cache checks): the first probe loads the kernels, only the second compiles
    root = Path(__file__).resolve().parents[2]
    shutil.copytree(root / "lifelong", tmp_path / "lifelong")
    shutil.copytree(root / "arenas", tmp_path / "lifelong" / "arenas")
    probe = ("import numpy as np\nfrom lifelong.arenas import World, load_arena\n"
             "w = World(load_arena('Test_Arena_2'))\n"
             "w.poses[0] = (0.3, 1.0, 0.0)\nw.blue[0] = (1.8, 1.0)\n"  # the blue robot 1.5 m straight ahead
             "print(int(w.readings(np.zeros(1, np.int64), np.zeros(1)).camera_count[0] > 0))")

    def sees() -> str:
        r = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": str(tmp_path)})
        assert r.returncode == 0, r.stderr
        return r.stdout.strip()

    assert sees() == "0"  # beyond the 5-pixel recognition range (0.92 m)
    robot = tmp_path / "lifelong" / "arenas" / "data" / "robots" / "e-puck.toml"
    robot.write_text(robot.read_text().replace("min_pixels = 5 ", "min_pixels = 2 "))
    assert sees() == "1"  # 2.29 m: the cached kernels were dropped and compiled with the new range
