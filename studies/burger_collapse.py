"""Why the Burger's compounds get worse with more steps: the policy's log-std and mean actions along one run.

Trains our PPO (the Burger's default: 38-64-64, 32 robots) on one task and, at each checkpoint, prints the
Gaussian head's log-std and what the mean action does on the stream's check starts (3 trials x 2,000 steps
from seed 30,000, in the task's test arena): the median and 95th percentile of |v| and |w| (actions are
normalized to [-1, 1], the drive limits) and the share of mean actions outside [-1, 1], which the
environment clips. Beside it the check itself (``studies/burger_peers.py``'s).

Backs: docs/results.md, "At the paper budget".

Run: python studies/burger_collapse.py --task B4 --at 100000 300000 600000 1000000
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from burger_peers import CHECK_SEED, ROBOT, TRIALS, check  # noqa: I001  (the study beside this one)
from lifelong.arenas.robot_world import make_world

from lifelong import PPO, Budget, PPOConfig, builtin_tasks
from lifelong.representation import FULL, features_for

STEPS = 2_000
"""Steps from each of the check's starts: its two episodes of 1,000 in one."""


def mean_actions(agent: PPO, task, features) -> np.ndarray:
    """The mean actions the policy takes from the check's starts, (TRIALS x STEPS, 2)."""
    world = make_world(task.resolve_arena(None), TRIALS)
    columns = [world.features.index(f) for f in features]
    readings = world.reset_all([CHECK_SEED + i for i in range(TRIALS)])
    taken = []
    for _ in range(STEPS):
        mean = agent._actor_np(readings.state[:, columns].astype(np.float32))
        taken.append(mean)
        readings = world.step(mean)
    return np.concatenate(taken)


def run(task_name: str, seed: int, at: list[int]) -> list[dict]:
    torch.set_num_threads(1)
    task = builtin_tasks(ROBOT)[task_name]
    features = features_for(FULL, task.features, ROBOT)
    agent = PPO(task.reward_function(), task.arena(), features, PPOConfig(hidden=(64, 64)), seed=seed)
    rows, spent = [], 0
    for steps in at:
        agent.learn(Budget(1, steps - spent))
        spent = steps
        means = mean_actions(agent, task, features)
        rows.append({"steps": steps, "log_std": agent.params.actor.log_std.tolist(),
                     "median_abs": np.median(np.abs(means), axis=0).tolist(),
                     "p95_abs": np.percentile(np.abs(means), 95, axis=0).tolist(),
                     "outside": (np.abs(means) > 1.0).mean(axis=0).tolist(),
                     "check": check(lambda x: agent._actor_np(x.astype(np.float32)), task, features)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="B4")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--at", type=int, nargs="+", default=[100_000, 300_000, 600_000, 1_000_000])
    args = parser.parse_args()
    print("| steps | log-std v, w | median abs v, w | 95th pct abs v, w | mean actions clipped v, w | check |")
    print("| --- | --- | --- | --- | --- | --- |")
    def pair(xs, fmt="{:.2f}"):
        return " / ".join(fmt.format(x) for x in xs)

    for r in run(args.task, args.seed, args.at):
        print(f"| {r['steps']:,} | {pair(r['log_std'])} | {pair(r['median_abs'])} | {pair(r['p95_abs'])} | "
              f"{pair(r['outside'], '{:.0%}')} | {r['check']:.1f} |")


if __name__ == "__main__":
    main()
