"""A privileged hand-written follower for p2: the reference its learned skill is measured against.

It cheats: it reads the blue robot's true position from the simulator, so it knows where to turn even when the
target is hidden or behind it. No policy on the 12-bit state can know that, so its score is a generous bar.

Backs: docs/results.md, the primitives' table: the 0.153 per step of a privileged follower, p2's
reference.

Run: python studies/p2_expert.py [--seed 20000] [--robots 10] [--steps 10000]
"""

from __future__ import annotations

import argparse

import numpy as np
from lifelong.arenas import EPuckVectorEnv

from lifelong import builtin_tasks


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=20_000)
    parser.add_argument("--robots", type=int, default=10)
    parser.add_argument("--steps", type=int, default=10_000)
    args = parser.parse_args()
    env = EPuckVectorEnv(args.robots, "Training_Arena_2", reward_fn=builtin_tasks()["p2"].reward_function())
    obs, _ = env.reset(seed=args.seed)
    total = 0.0
    for _ in range(args.steps):
        world = env.world
        to_blue = world.blue[:, 0] - world.poses[:, :2]
        bearing = np.arctan2(to_blue[:, 1], to_blue[:, 0]) - world.poses[:, 2]
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        turn = np.where(bearing > 0, 0, 2)
        ahead = (np.abs(bearing) < 0.15) | ((obs[:, 11] == 1) & (np.abs(bearing) < 0.3))
        obs, rewards, *_ = env.step(np.where(ahead, 1, turn))
        total += rewards.mean()
    print(f"privileged p2 expert, Training_Arena_2, seed {args.seed}: {total / args.steps:.3f} reward per step")


if __name__ == "__main__":
    main()
