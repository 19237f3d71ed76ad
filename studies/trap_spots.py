"""Where stored skills get stuck on black: run them in an arena and count the robots that sit with all three
ground sensors on black for ``--stuck`` steps in a row, by 0.1 m cell.

This is how the C1 trap was found to live in the lanes between black regions and walls (docs/tasks.md):
with the first test arenas, every stuck robot of the quick-scale C1 skills was within 0.1 m of a wall.

Backs: docs/tasks.md, "A black region near a wall reaches it": the count of robots stuck on black,
by cell, before and after the test arenas' black regions were extended to the walls.

Run (after ``lifelong --db out/quick.db experiment table3 --scale quick``):
    python studies/trap_spots.py out/quick.db quick/C1/scratch [--trials 5] [--robots 32] [--steps 20000]
        [--arena Test_Arena_4 | path/to/arena.toml]
Skills are looked up by tag: ``PREFIX/t0`` ... ``PREFIX/t{trials-1}``.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
from lifelong.arenas import load_arena
from lifelong.arenas.world import World

from lifelong import Library
from lifelong.measure.trials import StackedActors


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("db")
    parser.add_argument("prefix", help="tag prefix of the skills, e.g. quick/C1/scratch")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--robots", type=int, default=32, help="robots per skill")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--stuck", type=int, default=300, help="steps in a row all on black that count as stuck")
    parser.add_argument("--arena", default="Test_Arena_4")
    args = parser.parse_args()
    lib = Library(args.db)
    ids = [lib.skill_id_by_tag(f"{args.prefix}/t{i}") for i in range(args.trials)]
    if None in ids:
        raise SystemExit(f"no skill tagged {args.prefix}/t{ids.index(None)} in {args.db}")
    policies = [lib.policy(i) for i in ids]
    actors = StackedActors([p for p in policies for _ in range(args.robots)])
    n = args.robots * len(policies)
    world = World(load_arena(args.arena), n)
    readings = world.reset_all([20_000 + i for i in range(n)])
    rng = np.random.default_rng(0)
    on_black, stuck = np.zeros(n, np.int64), {}
    for _ in range(args.steps):
        readings = world.step(actors.sample(readings.state, rng))
        on_black = np.where(readings.state[:, 8:11].min(axis=1) > 0.99, on_black + 1, 0)
        for i in np.flatnonzero(on_black == args.stuck):
            stuck.setdefault(int(i), tuple(np.round(world.poses[i, :2], 1)))
    print(f"{len(stuck)} of {n} robots ({len(policies)} skills x {args.robots}) stuck on black for {args.stuck} "
          f"steps in {args.steps} steps of {args.arena}; where they first got stuck (x, y, by 0.1 m):")
    for (x, y), count in Counter(stuck.values()).most_common():
        print(f"  ({x:.1f}, {y:.1f}): {count}")


if __name__ == "__main__":
    main()
