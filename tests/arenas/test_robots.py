"""Robot files: the two built-in robots, a plugin's own, and every kind of bad file, each refused in one line."""

from __future__ import annotations

import numpy as np
import pytest
from lifelong.arenas import ArenaError, load_arena
from lifelong.arenas import epuck_body as epuck
from lifelong.arenas.robot_files import builtin_robot_file, load_robot, register_robot, robot_names
from lifelong.arenas.spec import parse_arena

BURGER = builtin_robot_file("turtlebot3-burger").read_text()


def test_builtin_robots_load():
    assert {"e-puck", "turtlebot3-burger"} <= set(robot_names())
    burger = load_robot("turtlebot3-burger")
    assert burger.continuous and burger.max_speed == 0.22 and burger.max_turn_rate == 2.84
    assert len(burger.features) == 24 + 8 + 3 + 3
    assert load_robot().name == "e-puck"


def test_the_e_puck_constants_come_from_its_file():
    spec = load_robot("e-puck")
    assert epuck.BODY_RADIUS == spec.body.radius == 0.037
    assert epuck.MAX_SPEED == 6.28 * 0.0205 and epuck.MAX_TURN_RATE == 2 * epuck.MAX_SPEED / 0.052
    assert epuck.FEATURES == ("pFR", "pRD", "pR", "pRR", "pRL", "pL", "pLD", "pFL", "gL", "gC", "gR", "c")
    assert epuck.IR_BEARINGS[2] == -np.pi / 2 and epuck.IR_BEARINGS[5] == np.pi / 2


@pytest.mark.parametrize(("old", "new", "message"), [
    ("radius = 0.1126", "radius = -0.1", "body.radius: Input should be greater than 0"),
    ('type = "lidar"', 'type = "sonar"', "unknown type 'sonar'"),
    ("beams = 360", "beams = 0", "beams: Input should be greater than 0"),
    ("beams = 360", "beams = 100", "must be a multiple of sectors"),
    ("max_range = 3.5", "max_range = 0.1", "min_range (0.12) must be below max_range (0.1)"),
    ('kind = "continuous"', 'kind = "hovering"', "unknown type 'hovering'"),
    ("[[sensors]]\ntype = \"lidar\"", "[[sensors]]\ntype = \"ir\"\nnames=[\"a\", \"b\"]\nbearings=[0.0]\nrange=1\n"
     "max_raw=1\nthreshold=0\n[[sensors]]\ntype = \"lidar\"", "2 names but 1 bearings"),
])
def test_bad_robot_files_say_the_file_and_field(tmp_path, old, new, message):
    assert old in BURGER
    path = tmp_path / "bad.toml"
    path.write_text(BURGER.replace(old, new).replace('name = "turtlebot3-burger"', 'name = "mine"'))
    with pytest.raises(ArenaError) as err:
        load_robot(path)
    assert str(path) in str(err.value) and message in str(err.value)
    assert "\n" not in str(err.value)
    assert "at least 1 item" not in str(err.value)  # a bad sensor is said once, not also as "no sensors"


def test_a_robot_without_a_camera_may_leave_out_its_blue_robot(tmp_path):
    """The blue robot's probe defaults to the body's radius; the Burger's file gives its own."""
    path = tmp_path / "plain.toml"
    blue = BURGER[BURGER.index("[blue_robot]"):]
    path.write_text(BURGER.replace(blue, "").replace('name = "turtlebot3-burger"', 'name = "plain"'))
    plain = load_robot(path)
    assert plain.blue_probe == plain.body.radius == 0.1126 and plain.blue_robot.speed_factor == 0.5
    assert load_robot("turtlebot3-burger").blue_probe == 0.09


def test_unknown_robot_and_unreadable_files(tmp_path):
    with pytest.raises(ArenaError, match="unknown robot 'hexapod'"):
        load_robot("hexapod")
    with pytest.raises(ArenaError, match="no such robot file"):
        load_robot(tmp_path / "missing.toml")
    (tmp_path / "b.toml").write_bytes(b"\xff\xfe")
    with pytest.raises(ArenaError, match="not UTF-8"):
        load_robot(tmp_path / "b.toml")
    (tmp_path / "e.toml").write_text(builtin_robot_file("e-puck").read_text())
    with pytest.raises(ArenaError, match="is the built-in robot's"):
        load_robot(tmp_path / "e.toml")


def test_a_plugin_registers_a_robot_and_an_arena_names_it(tmp_path):
    path = tmp_path / "wide.toml"
    path.write_text(BURGER.replace('name = "turtlebot3-burger"', 'name = "wide-burger"')
                    .replace("radius = 0.1126", "radius = 0.2"))
    spec = register_robot(path)
    assert spec.name in robot_names() and register_robot(path) == spec
    arena = parse_arena('name = "a"\nrobot = "wide-burger"\nsize = [3.0, 3.0]')
    assert arena.robot_spec.body.radius == 0.2
    with pytest.raises(ArenaError, match="built-in robot's"):
        register_robot(builtin_robot_file("turtlebot3-burger"))


def test_arenas_too_small_or_crowded_for_their_robot():
    with pytest.raises(ArenaError, match="size: 0.2 x 0.2 m is too small for the turtlebot3-burger"):
        parse_arena('name = "tiny"\nrobot = "turtlebot3-burger"\nsize = [0.2, 0.2]')
    crowded = ('name = "full"\nrobot = "turtlebot3-burger"\nsize = [0.5, 0.5]\n[[black_regions]]\nkind = "box"\n'
               'center = [0.25, 0.25]\nsize = [0.5, 0.5]')
    with pytest.raises(ArenaError, match="no free space for a start of the turtlebot3-burger"):
        parse_arena(crowded)
    with pytest.raises(ArenaError, match="robot: unknown robot 'nope'"):
        parse_arena('name = "x"\nrobot = "nope"')


def test_paper_arenas_name_no_robot_and_stay_the_e_pucks():
    arena = load_arena("Test_Arena_4")
    assert arena.robot is None and arena.robot_name == "e-puck"
    from lifelong.arenas import arena_to_dict

    assert "robot" not in arena_to_dict(arena)  # stored definitions, and so their identities, are unchanged


def test_an_environment_observes_what_its_arena_lets_its_sensors_read():
    from lifelong.arenas import EPuckEnv, RobotEnv
    from lifelong.arenas import epuck_body as epuck

    env = EPuckEnv("Test_Arena_1")  # no lights: the light sensor reads nothing here, so it is not observed
    assert env.features == epuck.FEATURES and env.observation_space.n == 12
    assert env.reset(seed=0)[0].shape == (12,)
    assert len(EPuckEnv("Test_Arena_1", full_state=True).features) == len(env.world.features)  # the trainer's
    burger = RobotEnv("Burger_Training_Arena_1")
    assert burger.observation_space.shape == (35,) and "lL" not in burger.features
    assert RobotEnv("Burger_Test_Arena").observation_space.shape == (38,)
