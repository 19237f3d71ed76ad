"""Sweep A2C hyperparameters for one task over several seeds, without touching a knowledge base.

Each ``--set`` is one variant (comma-separated ``name=value`` fields of ``A2CConfig``); the defaults are always
run first. Every variant trains ``--seeds`` skills (seeds 0, 1, ...) in the task's training arena and tests
each on unseen seeds (10 robots x 5 x 2,000 steps from seed 20,000) on the task's reward, in ``--test-arena``
(default: the scaffold for a primitive, Test_Arena_4 for a compound).

Backs: docs/tasks.md, the hyperparameter table (RMSprop, n_steps, gamma) and the primitives' per-seed
figures in docs/results.md (its "defaults" rows equal them).

Run: python studies/sweep.py p2 --episodes 20 --steps 5000 --seeds 6 --set robots=16 --set n_steps=4,gamma=0.8
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields

import numpy as np
from lifelong.arenas import load_arena

from lifelong import A2C, A2CConfig, Budget, builtin_tasks
from lifelong.measure.trials import Policy, evaluate_policy
from lifelong.representation import FULL, features_for

TYPES = {f.name: type(getattr(A2CConfig(), f.name)) for f in fields(A2CConfig)}


def parse_variant(text: str) -> dict:
    """``"robots=16,gamma=0.8"`` -> ``{"robots": 16, "gamma": 0.8}``, with the field's type."""
    out = {}
    for item in filter(None, text.split(",")):
        name, _, value = item.partition("=")
        if name not in TYPES:
            raise SystemExit(f"unknown A2CConfig field {name!r}; known: {', '.join(TYPES)}")
        out[name] = TYPES[name](value)
    return out


def run(job: tuple[str, dict, int, int, int, str]) -> float:
    """Train one seed of one variant and return its test reward per step."""
    import torch

    torch.set_num_threads(1)
    task_name, variant, seed, episodes, steps, test_arena = job
    task = builtin_tasks()[task_name]
    features = features_for(FULL, task.features)
    result = A2C(task.reward_function(), task.arena(), features, A2CConfig(**variant), seed=seed).learn(
        Budget(episodes, steps))
    policy = Policy(result.actor, result.architecture, tuple(features))
    test = evaluate_policy(policy, task.reward_function(), load_arena(test_arena), 10, 5, 2000, 20_000)
    return float(np.mean(test.per_trial)) / 2000


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("task", help="a built-in task: p1-p3, C1-C4")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], dest="variants", metavar="NAME=VALUE,...")
    parser.add_argument("--test-arena", default=None)
    args = parser.parse_args()
    task = builtin_tasks().get(args.task)
    if task is None:
        raise SystemExit(f"unknown task {args.task!r}; choose one of {', '.join(builtin_tasks())}")
    test_arena = args.test_arena or task.arena(scaffolded=task.kind == "primitive").name
    variants = [{}] + [parse_variant(v) for v in args.variants]
    jobs = [(args.task, v, seed, args.episodes, args.steps, test_arena) for v in variants for seed in range(args.seeds)]
    with ProcessPoolExecutor(2) as pool:
        scores = list(pool.map(run, jobs))
    print(f"{args.task}, {args.episodes} x {args.steps} steps, seeds 0-{args.seeds - 1}, tested in {test_arena} "
          "(reward per step):")
    for i, variant in enumerate(variants):
        mine = scores[i * args.seeds:(i + 1) * args.seeds]
        label = ", ".join(f"{k}={v}" for k, v in variant.items()) or "defaults"
        print(f"  {label:36s} mean {np.mean(mine):7.3f}   per seed: {', '.join(f'{s:.3f}' for s in mine)}")


if __name__ == "__main__":
    main()
