"""How the Burger's skills are tested changes what they score: acting by the Gaussian's mean, or drawing actions
as in training.

The paper-scale Table III on the Burger tests every skill by its mean action (as Stable-Baselines3 evaluates with
``deterministic=True``) over 50 x 20,000 steps from one start, and its scratch skills' trials split in two:
some score near the 5,000 maximum, others far below random, while the same skills' training reward (drawn
actions) is high on every seed. This reruns the test of stored skills both ways on the same starts: the mean,
and ``mean + std * N(0, 1)`` from each trial's own stream (``evaluate_trials(..., deterministic=False)``).

Backs: docs/results.md, "The Burger at the paper scale".

Run (on the knowledge base of ``lifelong experiment table3 --robot turtlebot3-burger --scale paper``):
    python studies/burger_test_protocol.py out/burger_paper.db --tasks B1 B2 B3 B4 --episodes 5
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from lifelong import Library
from lifelong.experiments import EVAL_SEED, RunTag
from lifelong.measure.trials import RANDOM, evaluate_trials

SCALE = "paper-turtlebot3-burger"
WHO = {"scratch": lambda task, i: RunTag.scratch(SCALE, task, i),
       "m1": lambda task, i: RunTag.composed(SCALE, task, "m1", i)}
"""The skills compared, by the tags Table III stores them under."""


def per_trial(lib: Library, task: str, trials: int, episodes: int, steps: int) -> dict[str, dict[str, list]]:
    """Each trial's mean reward per episode, for every skill of ``WHO`` and the random policy, acting by the
    mean and by draws, from Table III's test starts (trial i from 50,000 + i)."""
    spec = lib.task(task)
    skills = {who: [lib.skill_id_by_tag(str(tag(task, i))) for i in range(trials)] for who, tag in WHO.items()}
    missing = [who for who, ids in skills.items() if None in ids]
    if missing:
        raise SystemExit(f"{task}: no stored {', '.join(missing)} skill for every trial: run Table III first")
    policies = [lib.policy(k) for ids in skills.values() for k in ids] + [RANDOM] * trials
    seeds = [EVAL_SEED + i for i in range(trials)] * (len(WHO) + 1)
    out = {}
    for mode, deterministic in (("mean", True), ("drawn", False)):
        result = evaluate_trials(policies, spec.reward_function(), spec.arena(), episodes, steps, seeds=seeds,
                                 deterministic=deterministic)
        means = [float(np.mean(row)) for row in result.per_trial]
        out[mode] = {who: means[j * trials:(j + 1) * trials] for j, who in enumerate([*WHO, "random"])}
    return out


def table(rows: dict[str, dict[str, dict[str, list]]]) -> str:
    lines = ["| task | policy | acting by | test reward per episode | trials below random | normalized |",
             "| --- | --- | --- | --- | --- | --- |"]
    for task, modes in rows.items():
        for who in WHO:
            for mode, scores in modes.items():
                x, random, scratch = (np.mean(scores[k]) for k in (who, "random", "scratch"))
                below = sum(s < random for s in scores[who])
                lines.append(f"| {task} | {who} | {mode} | {x:.0f} ± {np.std(scores[who]):.0f} "
                             f"({' '.join(f'{s:.0f}' for s in scores[who])}) | {below}/{len(scores[who])} "
                             f"| {(x - random) / (scratch - random):.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db", help="the knowledge base Table III ran in")
    parser.add_argument("--tasks", nargs="+", default=["B1", "B2", "B3", "B4"])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=5, help="test episodes (Table III: 50)")
    parser.add_argument("--steps", type=int, default=20_000, help="steps per episode (Table III: 20,000)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    lib = Library(args.db)
    rows = {task: per_trial(lib, task, args.trials, args.episodes, args.steps) for task in args.tasks}
    print(f"{args.trials} trials x {args.episodes} x {args.steps:,} steps from Table III's test starts:")
    print(table(rows))


if __name__ == "__main__":
    main()
