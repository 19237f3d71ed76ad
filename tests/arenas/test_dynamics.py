import numpy as np
import pymunk
from lifelong.arenas import World, load_arena
from lifelong.arenas.epuck_body import BODY_RADIUS, CONTROL_PERIOD, FORWARD, MAX_SPEED, MAX_STEP


def test_forward_step_and_wall_stop(empty):
    world = World(empty, 1)
    world.reset_all([0])
    world.poses[0] = (1.9, 1.0, 0.0)
    r = world.step(np.array([FORWARD]))
    assert abs(r.forward[0] - MAX_STEP) < 1e-12
    for _ in range(50):
        r = world.step(np.array([FORWARD]))
    assert abs(world.poses[0, 0] - (2.0 - BODY_RADIUS)) < 1e-9
    assert r.forward[0] == 0.0, "pushing a wall is no displacement (the Fig. 9 hack earns nothing)"


def test_wall_stop_matches_pymunk(empty):
    """pymunk's contact solver on the same wall settles the body where our contact model puts it."""
    space = pymunk.Space()
    space.collision_slop = 1e-4
    space.add(pymunk.Segment(space.static_body, (2, 0), (2, 2), 0.0))
    body = pymunk.Body(0.15, pymunk.moment_for_circle(0.15, 0, BODY_RADIUS))
    body.position = (1.9, 1.0)
    space.add(body, pymunk.Circle(body, BODY_RADIUS))
    for _ in range(60):
        body.velocity = (MAX_SPEED, 0.0)
        for _ in range(8):
            space.step(CONTROL_PERIOD / 8)
    body.velocity = (0.0, 0.0)
    for _ in range(50):
        space.step(CONTROL_PERIOD / 8)
    assert abs(body.position.x - (2.0 - BODY_RADIUS)) < 2e-3


def test_same_seed_same_trajectory():
    spec = load_arena("Test_Arena_4")
    actions = np.random.default_rng(1).choice(3, (500, 8), p=[0.2, 0.6, 0.2])
    runs = []
    for _ in range(2):
        world = World(spec, 8)
        world.reset_all(list(range(8)))
        for a in actions:
            world.step(a)
        runs.append((world.poses.copy(), world.blue.copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_starts_are_free_and_never_on_black():
    spec = load_arena("Test_Arena_4")
    world = World(spec, 200)
    r = world.reset_all(list(range(200)))
    assert r.state[:, 8:11].sum() == 0
    assert (r.ir_raw < 2000).all()
