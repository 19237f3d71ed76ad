"""The second robot's sensor kernels against brute force: every beam cast against every shape."""

from __future__ import annotations

import math

import numpy as np
import pytest
from lifelong.arenas import ArenaError, load_arena
from lifelong.arenas.robot_world import RobotWorld, make_world
from lifelong.arenas.scanners import beam_directions, lidar_scan
from lifelong.arenas.spec import parse_arena

ARENA = """
name = "scan"
robot = "turtlebot3-burger"
size = [5.0, 4.0]
[[obstacles]]
kind = "box"
center = [1.5, 1.5]
size = [0.6, 0.4]
[[obstacles]]
kind = "box"
center = [3.6, 2.8]
size = [0.3, 0.9]
[[obstacles]]
kind = "circle"
center = [2.6, 1.2]
radius = 0.25
[[black_regions]]
kind = "circle"
center = [4.0, 1.0]
radius = 0.4
[[blue_robot]]
[[blue_robot]]
"""


def _brute_force(x, y, th, beams, max_range, segments, discs, blue, radius):
    """Each beam's nearest hit by plain numpy algebra, every shape tested."""
    angles = th + np.arange(beams) * (2 * np.pi / beams)
    dx, dy = np.cos(angles), np.sin(angles)
    best = np.full(beams, max_range)
    for x0, y0, x1, y1 in segments:
        ex, ey = x1 - x0, y1 - y0
        denom = dx * ey - dy * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((x0 - x) * ey - (y0 - y) * ex) / denom
            u = ((x0 - x) * dy - (y0 - y) * dx) / denom
        hit = (denom != 0) & (t >= 0) & (u >= 0) & (u <= 1)
        best = np.where(hit, np.minimum(best, t), best)
    for cx, cy, r in [*discs, *[(bx, by, radius) for bx, by in blue]]:
        fx, fy = x - cx, y - cy
        b = fx * dx + fy * dy
        c = fx * fx + fy * fy - r * r
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0))
        t = -b - root
        hit = (disc >= 0) & (t >= 0)
        best = np.where(hit, np.minimum(best, t), best)
    return best


@pytest.mark.parametrize("seed", range(6))
def test_lidar_matches_a_brute_force_ray_cast(seed):
    world = make_world(parse_arena(ARENA), 16)
    assert isinstance(world, RobotWorld)
    world.reset_all([seed * 100 + i for i in range(16)])
    rng = np.random.default_rng(seed)
    for _ in range(30):  # drive about, so that robots meet walls, obstacles and their blue robots
        world.step(rng.uniform(-1, 1, (16, 2)))
    lidar = world.lidar
    g = world.geometry
    ranges = world.ray_ranges()
    for i in range(16):
        x, y, th = world.poses[i]
        expected = _brute_force(x, y, th, lidar.beams, lidar.max_range, g.segments, g.discs, world.blue[i],
                                world.radius)
        np.testing.assert_allclose(ranges[i], expected, rtol=0, atol=1e-9)


def test_lidar_sees_a_wall_at_the_distance_geometry_says():
    arena = parse_arena('name = "empty"\nrobot = "turtlebot3-burger"\nsize = [4.0, 4.0]')
    world = make_world(arena, 1)
    world.reset_all([0])
    world.poses[0] = (1.0, 2.0, 0.0)  # facing +x: the wall is 3 m ahead, 1 m behind
    cb, sb = beam_directions(world.robot.sensor("lidar"))  # the Burger's: 360 beams all around
    out = np.empty((1, 360))
    lidar_scan(world.poses, cb, sb, 3.5, 4.0, 4.0, world.geometry.obstacle_segments, world.geometry.discs, world.blue,
               0.1126, out)
    assert out[0, 0] == pytest.approx(3.0, abs=1e-12)
    assert out[0, 180] == pytest.approx(1.0, abs=1e-12)
    assert out[0, 45] == pytest.approx(2.0 * math.sqrt(2), abs=1e-12)  # the corner-ward beam meets the top wall
    readings = world.readings(np.zeros((1, 2)), np.zeros(1))
    assert readings.feature("l00")[0] == pytest.approx((3.0 - 0.12) / (3.5 - 0.12), abs=1e-6)
    assert readings.feature("l12")[0] == pytest.approx((1.0 - 0.12) / (3.5 - 0.12), abs=1e-6)


def test_camera_bins_cover_a_blue_robot_straight_ahead():
    arena = parse_arena('name = "cam"\nrobot = "turtlebot3-burger"\nsize = [6.0, 6.0]\n[blue_robot]')
    world = make_world(arena, 1)
    world.reset_all([0])
    world.poses[0] = (1.0, 3.0, 0.0)
    world.blue[0, 0] = (3.0, 3.0)
    bins = world.readings(np.zeros((1, 2)), np.zeros(1)).sensor("camera_bins")[0]
    assert bins[3] > 0 and bins[4] > 0 and bins[0] == bins[7] == 0  # centred: the two middle bins
    assert bins[3] == pytest.approx(bins[4], abs=1e-6)
    half = math.asin(0.1126 / (2.0 - 0.1126))  # the angle it subtends from the camera at the robot's front
    assert bins.sum() * (1.0856 / 8) == pytest.approx(2 * half, abs=1e-6)
    world.poses[0, 2] = math.pi  # facing away: nothing
    assert world.readings(np.zeros((1, 2)), np.zeros(1)).sensor("camera_bins").sum() == 0


def test_reflectance_reads_black_floor():
    arena = parse_arena('name = "floor"\nrobot = "turtlebot3-burger"\nsize = [4.0, 4.0]\n'
                        '[[black_regions]]\nkind = "box"\ncenter = [3.0, 2.0]\nsize = [1.0, 4.0]')
    world = make_world(arena, 1)
    world.reset_all([0])
    world.poses[0] = (2.45, 2.0, 0.0)  # sensors 8 cm ahead, at x = 2.53: on black
    readings = world.readings(np.zeros((1, 2)), np.zeros(1))
    assert readings.sensor("reflectance")[0].tolist() == [1.0, 1.0, 1.0]
    world.poses[0, 2] = math.pi
    assert world.readings(np.zeros((1, 2)), np.zeros(1)).sensor("reflectance")[0].tolist() == [0.0, 0.0, 0.0]


def test_drive_limits_clip_the_command():
    world = make_world(parse_arena('name = "d"\nrobot = "turtlebot3-burger"\nsize = [4.0, 4.0]'), 3)
    velocity, taken = world.velocities(np.array([[2.0, 0.0], [0.0, -1.0], [1.0, 1.0]]))
    assert velocity[0].tolist() == pytest.approx([0.22, 0.0])
    assert velocity[1].tolist() == pytest.approx([0.0, -2.84])
    left, right = velocity[2, 0] - velocity[2, 1] * 0.08, velocity[2, 0] + velocity[2, 1] * 0.08
    assert max(abs(left), abs(right)) <= 0.08 * 2.84 + 1e-12  # each wheel within what the limits allow
    assert np.all(np.abs(taken) <= 1)


def test_the_e_puck_arenas_still_build_the_e_puck_world():
    from lifelong.arenas import World

    assert type(make_world(load_arena("Test_Arena_4"), 2)) is World


def test_a_forward_sonar_is_a_range_sensor_with_a_field_of_view(tmp_path):
    """Five beams fanned over 90 degrees ahead, right to left, one feature each: an obstacle straight ahead is
    seen by the middle beam alone, one behind by none."""
    from lifelong.arenas.robot_files import load_robot, register_robot

    robot = tmp_path / "sonar-bot.toml"
    robot.write_text('name = "sonar-bot"\n[body]\nradius = 0.05\nwheel_radius = 0.02\naxle_length = 0.08\n'
                     '[drive]\nmax_speed = 0.2\nmax_turn_rate = 2.0\ncontrol_period = 0.1\n'
                     '[actions]\nkind = "discrete"\nnames = ["left", "forward", "right"]\n'
                     'speed = [0.0, 1.0, 0.0]\nturn = [1.0, 0.0, -1.0]\n'
                     '[[sensors]]\ntype = "lidar"\nbeams = 5\nsectors = 5\nfov = 1.5707963267948966\n'
                     'min_range = 0.0\nmax_range = 1.0\n')
    register_robot(robot)
    sonar = load_robot("sonar-bot").sensor("lidar")
    np.testing.assert_allclose(np.degrees(sonar.angles()), [-45, -22.5, 0, 22.5, 45])
    arena = parse_arena('name = "sonar"\nrobot = "sonar-bot"\nsize = [3.0, 3.0]\n'
                        '[[obstacles]]\nkind = "box"\ncenter = [1.8, 1.5]\nsize = [0.1, 0.1]\n')
    world = make_world(arena, 1)
    world.reset_all([0])
    world.poses[0] = (1.25, 1.5, 0.0)  # facing +x: the box's face 0.5 m ahead, walls 1.25 m behind
    readings = world.readings(np.zeros(1, np.int64), np.zeros(1))
    ahead = readings.sensor("lidar")[0]
    assert ahead[2] == pytest.approx(0.5, abs=1e-9) and (np.delete(ahead, 2) == 1.0).all(), ahead
    world.poses[0] = (1.25, 1.5, np.pi)  # facing -x: nothing within 1 m ahead
    assert (world.readings(np.zeros(1, np.int64), np.zeros(1)).sensor("lidar")[0] == 1.0).all()


BOT = ('name = "{name}"\n[body]\nradius = 0.05\nwheel_radius = 0.02\naxle_length = 0.08\n'
       '[drive]\nmax_speed = 0.2\nmax_turn_rate = 2.0\ncontrol_period = 0.1\n'
       '[actions]\nkind = "discrete"\nnames = ["left", "forward", "right"]\n'
       'speed = [0.0, 1.0, 0.0]\nturn = [1.0, 0.0, -1.0]\n')
RING = '[[sensors]]\ntype = "lidar"\nbeams = 16\nsectors = 8\nmin_range = 0.0\nmax_range = 2.0\n'
SONAR = ('[[sensors]]\ntype = "lidar"\nprefix = "s"\nbeams = 5\nsectors = 5\nfov = 1.5707963267948966\n'
         'min_range = 0.0\nmax_range = 1.0\n')
FRONT = '[[sensors]]\ntype = "reflectance"\nnames = ["gFL", "gFR"]\noffsets = [[0.04, 0.01], [0.04, -0.01]]\n'
REAR = '[[sensors]]\ntype = "reflectance"\nnames = ["gBL", "gBR"]\noffsets = [[-0.04, 0.01], [-0.04, -0.01]]\n'


def _readings_of(tmp_path, name: str, sensors: str, pose: tuple[float, float, float]):
    from lifelong.arenas.robot_files import register_robot

    path = tmp_path / f"{name}.toml"
    path.write_text(BOT.format(name=name) + sensors)
    register_robot(path)
    arena = parse_arena(f'name = "a-{name}"\nrobot = "{name}"\nsize = [3.0, 3.0]\n'
                        '[[obstacles]]\nkind = "box"\ncenter = [1.8, 1.5]\nsize = [0.1, 0.1]\n'
                        '[[black_regions]]\nkind = "box"\ncenter = [1.0, 1.5]\nsize = [0.3, 3.0]\n')
    world = make_world(arena, 1)
    world.reset_all([0])
    world.poses[0] = pose
    return world.readings(np.zeros(1, np.int64), np.zeros(1))


def test_a_robot_carries_several_sensors_of_one_type_each_reading_as_it_would_alone(tmp_path):
    """A lidar ring beside a forward sonar, two pairs of downward sensors: each reads under its own names what
    it reads on a robot that carries it alone, and ``sensor(type)`` gives the columns of all of that type."""
    pose = (1.18, 1.5, 0.0)  # the rear pair over black (x <= 1.15), the front pair on white
    both = _readings_of(tmp_path, "two-of-each", RING + SONAR + FRONT + REAR, pose)
    assert both.features == (*(f"l{k:02d}" for k in range(8)), *(f"s{k:02d}" for k in range(5)),
                             "gFL", "gFR", "gBL", "gBR")
    ring = _readings_of(tmp_path, "ring-only", RING, pose)
    sonar = _readings_of(tmp_path, "sonar-only", SONAR, pose)
    assert [both.feature(f"l{k:02d}")[0] for k in range(8)] == ring.state[0].tolist()
    assert [both.feature(f"s{k:02d}")[0] for k in range(5)] == sonar.state[0].tolist()
    assert both.sensor("lidar").shape == (1, 13) and both.sensor("reflectance")[0].tolist() == [0, 0, 1, 1]


def test_two_range_sensors_under_one_prefix_are_refused_naming_the_names(tmp_path):
    from lifelong.arenas.robot_files import parse_robot

    with pytest.raises(ArenaError, match="l00, l01, l02, l03, l04 appear twice"):
        parse_robot(BOT.format(name="clash") + RING + SONAR.replace('prefix = "s"\n', ""))


EPUCK_KINDS = ('[[sensors]]\ntype = "ir"\nnames = ["pF", "pL"]\nbearings = [0.0, 1.5707963267948966]\n'
               'range = 0.04\nmax_raw = 2000.0\nthreshold = 500.0\n'
               '[[sensors]]\ntype = "ground"\nnames = ["gC"]\noffsets = [[-0.04, 0.0]]\nblack_raw = 400.0\n'
               'white_raw = 100.0\nthreshold = 300.0\n'
               '[[sensors]]\ntype = "camera"\nnames = ["c"]\nfov = 1.0\nwidth = 52\nheight = 39\nmin_pixels = 2\n')


def test_ir_ground_and_camera_work_on_any_body(tmp_path):
    """The e-puck's kinds of sensor on another robot: an IR bit on within its reach of an obstacle (the box's face
    0.02 m ahead of the body, nothing within 0.04 m to the left), a ground bit on black, a camera bit off with
    no blue robot in the arena."""
    readings = _readings_of(tmp_path, "epuck-kinds", EPUCK_KINDS, (1.18, 1.5, 0.0))
    assert readings.features == ("pF", "pL", "gC", "c")
    assert readings.state[0].tolist() == [0.0, 0.0, 1.0, 0.0]  # the box is 0.57 m ahead: out of reach
    near = _readings_of(tmp_path, "epuck-kinds-near", EPUCK_KINDS, (1.68, 1.5, 0.0))  # face at 1.75: 0.02 m
    assert near.feature("pF")[0] == 1.0 and near.feature("pL")[0] == 0.0 and near.feature("gC")[0] == 0.0
