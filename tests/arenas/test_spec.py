import numpy as np
import pytest
from lifelong.arenas import ArenaError, builtin_arena_names, load_arena

BAD = {
    "unknown key": ('name = "a"\ncolour = "red"\n', "colour"),
    "negative size": ('name = "a"\nsize = [-2.0, 2.0]\n', "size"),
    "obstacle outside": ('name = "a"\n[[obstacles]]\nkind = "box"\ncenter = [2.1, 1.0]\nsize = [0.2, 0.2]\n',
                         "outside"),
    "overlap": ('name = "a"\n[[obstacles]]\nkind = "box"\ncenter = [1.0, 1.0]\nsize = [0.2, 0.2]\n'
                '[[obstacles]]\nkind = "circle"\ncenter = [1.1, 1.0]\nradius = 0.1\n', "overlap"),
    "no free space": ('name = "a"\n[[black_regions]]\nkind = "box"\ncenter = [1.0, 1.0]\nsize = [2.0, 2.0]\n',
                      "no free space"),
    "NaN obstacle": ('name = "a"\n[[obstacles]]\nkind = "circle"\ncenter = [nan, 1.0]\nradius = 0.1\n',
                     "obstacles.0.center.0: Input should be a finite number"),
    "NaN black floor": ('name = "a"\n[[black_regions]]\nkind = "box"\ncenter = [1.0, nan]\nsize = [0.2, 0.2]\n',
                        "black_regions.0.center.1: Input should be a finite number"),
    "infinite blue robot": ('name = "a"\n[blue_robot]\nspeed = inf\n', "speed: Input should be a finite number"),
}


def test_ten_builtin_arenas_of_the_e_puck_and_five_of_the_burger():
    names = builtin_arena_names()
    epuck = [n for n in names if load_arena(n).robot is None]
    assert len(epuck) == 10 and len(names) == 15 and "Mixed_Test_Arena" in epuck
    for name in epuck:
        assert load_arena(name).size == (2.0, 2.0)
    for name in set(names) - set(epuck):
        assert load_arena(name).robot == "turtlebot3-burger" and load_arena(name).size == (6.0, 6.0)


def black_fraction(spec, resolution: float = 0.01) -> float:
    """Share of the floor that is black, on a grid of ``resolution`` metres."""
    width, height = spec.size
    xs, ys = np.meshgrid(np.arange(resolution / 2, width, resolution), np.arange(resolution / 2, height, resolution))
    black = np.zeros_like(xs, dtype=bool)
    for region in spec.black_regions:
        black |= region.distance(xs, ys) == 0
    return float(black.mean())


def test_black_covers_a_real_share_of_the_floor():
    for name in ("Training_Arena_3", "Test_Arena_1", "Test_Arena_2", "Test_Arena_4"):
        assert black_fraction(load_arena(name)) > 0.15


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_arena_file_names_file_field_and_problem(tmp_path, case):
    text, needle = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ArenaError) as err:
        load_arena(path)
    assert str(path) in str(err.value) and needle in str(err.value)


def test_unknown_arena_name_lists_the_choices():
    with pytest.raises(ArenaError, match="Test_Arena_4"):
        load_arena("Test_Arena_9")


def test_free_start_cells_are_the_cells_clear_of_every_shape():
    """Checking each shape only near itself finds exactly the cells a check of every cell against every shape
    finds, in the same order (starts are drawn from them by index)."""
    from lifelong.arenas.epuck_body import BODY_RADIUS, GROUND_OFFSETS
    from lifelong.arenas.spec import START_CLEARANCE, free_start_cells, parse_arena

    text = 'name = "a"\nsize = [3.0, 2.0]\n'
    for k in range(12):
        text += f'[[obstacles]]\nkind = "circle"\ncenter = [{0.2 + 0.23 * k:.2f}, 0.6]\nradius = 0.06\n'
    text += '[[obstacles]]\nkind = "box"\ncenter = [1.5, 1.5]\nsize = [0.7, 0.05]\n'
    text += '[[black_regions]]\nkind = "box"\ncenter = [0.3, 1.7]\nsize = [0.6, 0.6]\n'
    text += '[[black_regions]]\nkind = "circle"\ncenter = [2.9, 1.9]\nradius = 0.3\n'
    spec = parse_arena(text)
    margin, reach = BODY_RADIUS + START_CLEARANCE, float(np.hypot(*GROUND_OFFSETS[0]))
    xs, ys = np.meshgrid(np.arange(margin, 3.0 - margin + 1e-9, 0.02), np.arange(margin, 2.0 - margin + 1e-9, 0.02))
    x, y = xs.ravel(), ys.ravel()
    ok = np.ones_like(x, dtype=bool)
    for shape in spec.obstacles:
        ok &= shape.distance(x, y) > margin
    for region in spec.black_regions:
        ok &= region.distance(x, y) > reach
    assert np.array_equal(free_start_cells(spec), np.stack([x[ok], y[ok]], axis=1))


def test_an_arena_of_thousands_of_obstacles_loads():
    """Only obstacles whose boxes meet are compared (pairs of 2,000 would be two million shape checks)."""
    text = 'name = "a"\nsize = [20.0, 20.0]\n' + "".join(
        f'[[obstacles]]\nkind = "circle"\ncenter = [{0.5 + 0.4 * (i % 45):.1f}, {0.5 + 0.4 * (i // 45):.1f}]\n'
        'radius = 0.05\n' for i in range(2000))
    from lifelong.arenas.spec import parse_arena

    assert len(parse_arena(text).obstacles) == 2000
    clash = text + '[[obstacles]]\nkind = "box"\ncenter = [0.55, 0.5]\nsize = [0.1, 0.1]\n'
    with pytest.raises(ArenaError, match=r"obstacles\[0\] and obstacles\[2000\] overlap"):
        parse_arena(clash)
