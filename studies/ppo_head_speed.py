"""What the fused Gaussian path of PPO buys: the Burger's b1 trained with it (an epoch a numba call,
``lifelong.agents.ppo_epoch``, the head one pass) and with the minibatch loop over the numpy operations it
replaces (``ppo_gradients(fused=False)``), alternating in one process, and whether the two give the same
actor.

Backs: docs/performance.md, "The Burger".

Run: python studies/ppo_head_speed.py [--steps 40000 --pairs 3]
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import torch

from lifelong.agents import ppo, update
from lifelong.agents.config import Budget
from lifelong.agents.learners import learner_for, robot_defaults
from lifelong.representation import FULL, features_for
from lifelong.tasks import builtin_tasks

ROBOT = "turtlebot3-burger"


def rate(steps: int, fused: bool) -> tuple[float, dict]:
    """Training steps/s of one b1 run from seed 0 (64 robots, as ``lifelong bench train``), and its actor."""
    task, config = builtin_tasks(ROBOT)["b1"], robot_defaults(ROBOT, None, robots=64)
    agent = learner_for(config)(task.reward_function(), task.arena(), features_for(FULL, task.features, ROBOT),
                                config, seed=0)
    fits = ppo.ppo_epoch.fits
    if not fused:
        ppo.ppo_gradients = partial(update.ppo_gradients, fused=False)
        ppo.ppo_epoch.fits = lambda *_: False  # the minibatch loop
    try:
        start = time.perf_counter()
        result = agent.learn(Budget(1, steps))
    finally:
        ppo.ppo_gradients, ppo.ppo_epoch.fits = update.ppo_gradients, fits
    return result.steps / (time.perf_counter() - start), result.actor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=40_000)
    parser.add_argument("--pairs", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rate(4096, True)  # compiled and warm
    for _ in range(args.pairs):
        (fused, a), (plain, b) = rate(args.steps, True), rate(args.steps, False)
        same = all(torch.equal(a[k], b[k]) for k in a)
        print(f"fused {fused:,.0f} steps/s, numpy {plain:,.0f}: {fused / plain:.2f}x, the same actor: {same}")


if __name__ == "__main__":
    main()
