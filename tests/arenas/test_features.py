"""Sensors as a registry: registration rules, user sensors in the world, features read by name."""

import math

import numpy as np
import pytest
from lifelong.arenas import ArenaError, Feature, Sensor, SensorError, World, arena_from_dict, arena_to_dict, parse_arena
from lifelong.arenas import features as registry
from lifelong.arenas.sensor_plugins import register_sensor
from lifelong.arenas.spec import ArenaSpec, BlueRobot, Box, Light

from tests.arenas.conftest import readings_at


def _heading_bits(world: World) -> np.ndarray:
    """A toy compass: raw cos and sin of each robot's heading."""
    return np.stack([np.cos(world.poses[:, 2]), np.sin(world.poses[:, 2])], axis=1)


@pytest.fixture
def compass():
    sensor = register_sensor(Sensor("compass", (Feature("east", 0.5, -1.0, 1.0),
                                                         Feature("north", 0.5, -1.0, 1.0)), _heading_bits))
    yield sensor
    registry._SENSORS.pop("compass")


def test_paper_features_come_first_in_the_paper_order(compass):
    names = registry.feature_names()
    assert names[:12] == registry.PAPER_FEATURES
    assert names[12:] == ("east", "north", "lL", "lF", "lR")  # then the other sensors by name: compass, light
    assert registry.canonical(["north", "gL", "pFR", "unknown_x"]) == ("pFR", "gL", "north", "unknown_x")


def test_a_tasks_features_keep_their_order_when_its_sensor_is_not_registered():
    """A stored task of a plugin's sensor (bL, bF, bR: not alphabetical) read by a process without the plugin:
    the order is the stored one (it was sorted, bF, bL, bR, and a composition stored its columns so)."""
    register_sensor(Sensor("beacon", tuple(Feature(n, 0.5, 0.0, 1.0) for n in ("bL", "bF", "bR")),
                                    _heading_bits_3))
    try:
        stored = registry.canonical(["bR", "gL", "bL", "bF"])  # as the task was defined, with its plugin
        assert stored == ("gL", "bL", "bF", "bR")
    finally:
        registry._SENSORS.pop("beacon")
    assert registry.canonical(stored) == stored  # without it
    assert registry.canonical(["gL", "bL", "bF", "bR", "pFR", "bL"]) == ("pFR", "gL", "bL", "bF", "bR")


def _heading_bits_3(world: World) -> np.ndarray:
    return np.repeat(_heading_bits(world)[:, :1], 3, axis=1)


def test_a_registered_sensor_is_computed_and_read_by_name(compass, empty):
    r = readings_at(empty, 1.0, 1.0, math.pi / 2)  # facing north
    assert r.feature("north")[0] == 1 and r.feature("east")[0] == 0
    assert r.raw("north")[0] == pytest.approx(1.0)
    assert r.sensor("compass").shape == (1, 2)
    assert r.state[0, list(r.features).index("north")] == 1


@pytest.mark.parametrize("sensor,match", [
    (Sensor("ir", (Feature("x1", 0.0),), _heading_bits), "already registered"),
    (Sensor("dup", (Feature("gL", 0.0),), _heading_bits), "already provided by sensor 'ground'"),
    (Sensor("two", (Feature("a1", 0.0), Feature("a1", 0.0)), _heading_bits), "twice"),
    (Sensor("bad name", (Feature("a1", 0.0),), _heading_bits), "must start with a letter"),
    (Sensor("empty", (), _heading_bits), "no features"),
    (Sensor("nocompute", (Feature("a1", 0.0),), None), "compute must be a function"),
    (Sensor("nan", (Feature("a1", math.nan),), _heading_bits), "finite"),
])
def test_bad_sensors_are_refused_with_the_reason(sensor, match):
    before = registry.feature_names()
    with pytest.raises(SensorError, match=match):
        register_sensor(sensor)
    assert registry.feature_names() == before


@pytest.mark.parametrize("compute,match", [
    (lambda world: np.zeros(3), "'broken' returned shape \\(3,\\) for 2 robots"),
    (lambda world: np.full((world.num_robots, 1), np.nan), "NaN"),
    (lambda world: 1 / 0, "'broken' failed on a world of 2 robots: ZeroDivisionError"),
])
def test_a_broken_sensor_is_refused_at_registration(compute, match):
    with pytest.raises(SensorError, match=match):
        register_sensor(Sensor("broken", (Feature("b1", 0.0),), compute))
    assert "broken" not in {s.name for s in registry.sensors()}


def test_a_sensor_that_breaks_later_is_named(empty):
    calls = {"n": 0}

    def flaky(world):
        calls["n"] += 1
        return np.zeros((world.num_robots, 1)) if calls["n"] == 1 else np.zeros(3)

    register_sensor(Sensor("flaky", (Feature("f1", 0.0),), flaky))
    try:
        with pytest.raises(SensorError, match="'flaky' returned shape"):
            World(empty, 2).reset_all([0, 1])
    finally:
        registry._SENSORS.pop("flaky")


def test_several_blue_robots_from_toml_are_counted_by_the_camera():
    spec = parse_arena('name = "two"\n[[blue_robot]]\n[[blue_robot]]\nspeed = 0.05\n')
    assert len(spec.blue_robots) == 2
    world = World(spec, 1)
    world.reset_all([0])
    world.poses[0] = (0.5, 1.0, 0.0)
    world.blue[0] = [(1.0, 1.0), (1.0, 1.15)]
    readings = world.readings(np.array([-1]), np.zeros(1))
    assert readings.camera_count[0] == 2 and readings.feature("c")[0] == 1
    assert readings.facts.blue_distances()[0] == pytest.approx([0.5, math.hypot(0.5, 0.15)])
    for _ in range(200):  # blue robots keep apart and inside the walls
        world.step(np.array([1]))
        assert np.hypot(*(world.blue[0, 0] - world.blue[0, 1])) > 2 * 0.037 - 1e-6
        assert (world.blue[0] > 0).all() and (world.blue[0] < 2).all()


def test_one_blue_robot_keeps_its_stored_form():
    spec = ArenaSpec(name="one", blue_robot=BlueRobot())
    assert arena_to_dict(spec)["blue_robot"] == {}
    assert arena_from_dict(arena_to_dict(spec)) == spec
    many = ArenaSpec(name="many", blue_robot=(BlueRobot(), BlueRobot(speed=0.1)))
    assert arena_from_dict(arena_to_dict(many)) == many


def test_the_light_sensor_reads_sectors_and_is_blocked_by_obstacles(make_spec):
    spec = make_spec(lights=[Light(center=(1.5, 1.0))])
    ahead = readings_at(spec, 1.0, 1.0, 0.0)
    assert (ahead.feature("lF")[0], ahead.feature("lL")[0], ahead.feature("lR")[0]) == (1, 0, 0)
    assert ahead.raw("lF")[0] == pytest.approx(1.0 / (1.0 + (0.5 / 0.5) ** 2))
    assert readings_at(spec, 1.0, 1.0, -math.pi / 2).feature("lL")[0] == 1  # facing south: light on the left
    assert readings_at(spec, 1.0, 1.0, math.pi / 2).feature("lR")[0] == 1
    hidden = make_spec(lights=[Light(center=(1.5, 1.0))], obstacles=[Box(center=(1.25, 1.0), size=(0.05, 0.3))])
    assert readings_at(hidden, 1.0, 1.0, 0.0).sensor("light")[0].tolist() == [0.0, 0.0, 0.0]
    facts = ahead.facts
    assert facts.light_distances()[0, 0] == pytest.approx(0.5) and facts.light_bearings()[0, 0] == pytest.approx(0)


def test_no_lights_means_the_light_sensor_is_not_run(empty):
    world = World(empty, 2)
    assert [s.name for s, *_ in world.layout.active] == []
    readings = world.reset_all([0, 1])
    assert readings.sensor("light").tolist() == [[0.0] * 3] * 2 and not readings.feature("lF").any()


@pytest.mark.parametrize("toml,match", [
    ('name = "a"\n[[lights]]\ncenter = [2.5, 1.0]\n', "lights.0|lights\\[0\\].*outside"),
    ('name = "a"\n[[obstacles]]\nkind = "circle"\ncenter = [1, 1]\nradius = 0.2\n[[lights]]\ncenter = [1.05, 1.0]\n',
     "overlaps obstacles\\[0\\]"),
    ('name = "a"\n[[lights]]\ncenter = [1, 1]\n[[lights]]\ncenter = [1.01, 1]\n', "overlap"),
    ('name = "a"\n[[lights]]\ncenter = [1, 1]\nintensity = 2\n', "lights.0.intensity"),
    ('name = "a"\nblue_robot = []\n', "empty list"),
])
def test_bad_objects_name_the_file_and_field(toml, match):
    with pytest.raises(ArenaError, match=f"my.toml: .*({match})"):
        parse_arena(toml, source="my.toml")
