"""How long learning from scratch takes on the Burger: each task trained with our PPO (the Burger's default:
two hidden layers of 64, 32 robots, representation #1) for a long budget, checked every ``--every`` steps as
the stream checks a skill (3 trials x 2 x 1,000 steps from seed 30,000, deterministic mean action, in the
task's test arena for a compound, its scaffold for a primitive), beside the random policy.

It reports, per task, the best check reward and the first step count at which the check reached 0.95 of the
way from random to that best (the e-puck's figure in docs/results.md is the same measure against its 1M-step
skill): the budget a task needs before scratch has converged.

Backs: docs/tasks.md, "The Burger's budget", and docs/results.md, "The second robot".

Run: python studies/burger_budget.py --tasks b1 b2 b3 B1 B4 B7 --steps 1000000 --every 50000 --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from burger_peers import ROBOT, check  # noqa: I001  (the study beside this one: python studies/...)

from lifelong import PPO, Budget, PPOConfig, builtin_tasks
from lifelong.agents.networks import numpy_actor
from lifelong.representation import FULL, features_for


def run(job: tuple[str, int, int, int]) -> dict:
    name, seed, steps, every = job
    torch.set_num_threads(1)
    task = builtin_tasks(ROBOT)[name]
    features = features_for(FULL, task.features, ROBOT)
    agent = PPO(task.reward_function(), task.arena(), features, PPOConfig(hidden=(64, 64)), seed=seed)
    start, curve, training = time.perf_counter(), [], []
    for spent in range(every, steps + 1, every):
        result = agent.learn(Budget(max(1, every // 10_000), min(every, 10_000)))
        training += result.episode_rewards
        forward = numpy_actor(result.architecture, result.actor)
        curve.append((spent, check(lambda x, f=forward: f(x.astype(np.float32)), task, features)))
    rng = np.random.default_rng(0)
    random = check(lambda x: rng.uniform(-1, 1, (len(x), 2)), task, features)
    best = max(r for _, r in curve)
    goal = random + 0.95 * (best - random)
    reached = next((s for s, r in curve if r >= goal), None) if best > random else None  # None: never above random
    return {"task": name, "seed": seed, "curve": curve, "training": training, "random": random, "best": best,
            "reached_095_at": reached, "steps": steps, "wall_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["b1", "b2", "b3", "b4", "B1", "B4", "B7"])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--every", type=int, default=50_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="out/burger_budget.json")
    args = parser.parse_args()
    jobs = [(t, s, args.steps, args.every) for t in args.tasks for s in range(args.seeds)]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for r in pool.map(run, jobs):  # each printed and saved as it comes
            at = r["reached_095_at"]
            where = "never above random" if at is None else f"at {at:,} of {r['steps']:,} steps ({at / r['steps']:.0%})"
            print(f"{r['task']} seed {r['seed']}: random {r['random']:.1f}, best check {r['best']:.1f}, 0.95 of "
                  f"the way {where}; checks {[round(x) for _, x in r['curve']]}; {r['wall_s']:.0f} s", flush=True)
            rows.append(r)
            Path(args.out).write_text(json.dumps(rows))


if __name__ == "__main__":
    main()
