"""C1 (avoid obstacles AND avoid black) skills that get trapped in long tests: how often, and why.

A C1 skill that ends up deep inside a black region, all three ground sensors on black, turns in place for
good: the state there (IR quiet, ground all black) is the same as at a region's edge, where turning is right,
and every C1 skill measured turns there with certainty (P(forward) = 0.000). On the first test arenas, robots
got there through 5-7.5 cm lanes between black regions and walls; the arenas now extend those regions to the
walls (docs/tasks.md), and this script measures what is left. It trains C1 from scratch
(Test_Arena_1), p1 and p3 (their scaffolds), for every ``--gamma`` and ``--reward``, and tests each skill on
that reward's C1 in Test_Arena_4 with ``--robots`` robots per skill for ``--test-steps`` steps from seed
20,000. It prints the reward per step, the share of robots trapped (averaging below -0.1 per step over their
last 5,000 steps), each C1 skill's P(forward | IR quiet, all black) and, for p1 and p3 alone,
(x - random) / (C1 scratch - random): at most 0.8, or the compound is not really compound.
Trapping is rare and absorbing, so short tests miss it: use ``--test-steps`` of 100,000 or more.

Rewards (``P f (1 - x) - B x - Q f q``, P = B = 0.25, Q = 0.75; ``x`` each primitive's failure):
- ``level``: q = x, the shipped reward (lifelong/rewards.py);
- ``grow``: q = max(x - x_before, 0), only driving *into* failure costs Q;
- ``steady``: q = x, except 0 while failing fully on this step and the one before (deep inside black).
The last two need the previous step's failure, which the library's pure rewards do not see: here each reward
remembers it (one reward object per world, never reset in these runs).

Backs: docs/tasks.md, "Why this reward": the shipped reward keeps C1 compound at either discount,
where rewards that charge only driving *into* black do not (p1 alone then scores 0.83-0.90 of C1's own).

Run: python studies/c1_trap.py [--episodes 50] [--steps 20000] [--seeds 4] [--gamma 0.9 --gamma 0.97]
     [--reward level --reward grow] [--robots 16] [--test-steps 100000]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
from lifelong.arenas import Readings, load_arena
from lifelong.arenas.epuck_body import GROUND_NAMES

from lifelong import A2C, Budget, builtin_tasks
from lifelong.agents.networks import numpy_actor
from lifelong.experiments import SCALES
from lifelong.measure.trials import RANDOM, Policy, evaluate_trials
from lifelong.representation import FULL, features_for
from lifelong.rewards import FAILING, FAILING_FORWARD, PROGRESS, black_failure, obstacle_failure, progress

FAILURES = {"p1": obstacle_failure, "p3": black_failure}
TRAPPED_BELOW, TAIL = -0.1, 5  # per step, over the last TAIL episodes of 1,000 steps
TEST_ARENA, TEST_SEED = "Test_Arena_4", 20_000


class Reward:
    """A primitive's reward under one variant; remembers the last failure per robot for ``grow``/``steady``."""

    def __init__(self, failure: Callable[[Readings], np.ndarray], variant: str) -> None:
        self.failure, self.variant, self.before = failure, variant, None

    def __call__(self, readings: Readings) -> np.ndarray:
        f, x = progress(readings), self.failure(readings)
        before = x if self.before is None or self.before.shape != x.shape else self.before
        self.before = x
        if self.variant == "grow":
            q = np.maximum(x - before, 0.0)
        elif self.variant == "steady":
            q = np.where((x >= 1.0) & (before >= 1.0), 0.0, x)
        else:
            q = x
        return PROGRESS * f * (1 - x) - FAILING * x - FAILING_FORWARD * f * q


def reward(task: str, variant: str) -> Callable[[Readings], np.ndarray]:
    """``task``'s reward (p1, p3 or C1 = their mean) under ``variant``, with fresh memory."""
    parts = [Reward(FAILURES[n], variant) for n in (["p1", "p3"] if task == "C1" else [task])]
    return lambda readings: sum(p(readings) for p in parts) / len(parts)


def train(job: tuple[str, str, float, int, int, int]) -> Policy:
    import torch

    torch.set_num_threads(1)
    task, variant, gamma, seed, episodes, steps = job
    spec = builtin_tasks()[task]
    features = tuple(features_for(FULL, spec.features))
    result = A2C(reward(task, variant), spec.arena(), features, replace(SCALES["paper"].config, gamma=gamma),
                 seed=seed).learn(Budget(episodes, steps))
    return Policy(result.actor, result.architecture, features)


def test(job: tuple[str, list[Policy], int, int]) -> list[tuple[float, float]]:
    """(reward per step, share trapped) of each policy on C1's reward, ``robots`` robots each."""
    variant, policies, robots, steps = job
    trials = [p for p in policies for _ in range(robots)]
    result = evaluate_trials(trials, reward("C1", variant), load_arena(TEST_ARENA), max(steps // 1000, TAIL),
                             1000, TEST_SEED)
    per_step = np.array(result.per_trial).reshape(len(policies), robots, -1) / 1000
    return [(float(p.mean()), float((p[:, -TAIL:].mean(axis=1) < TRAPPED_BELOW).mean())) for p in per_step]


def forward_on_black(policy: Policy) -> float:
    """P(forward) in the state of a robot deep inside black: IR quiet, no blue robot, all ground sensors black."""
    x = np.array([[1.0 if f in GROUND_NAMES else 0.0 for f in policy.features]], np.float32)
    logits = numpy_actor(policy.architecture, policy.actor)(x)[0]
    p = np.exp(logits - logits.max())
    return float(p[1] / p.sum())


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--gamma", type=float, action="append")
    parser.add_argument("--reward", action="append", choices=["level", "grow", "steady"])
    parser.add_argument("--robots", type=int, default=16)
    parser.add_argument("--test-steps", type=int, default=100_000)
    args = parser.parse_args()
    seeds = range(args.seeds)
    print(f"C1 in {TEST_ARENA}, reward per step (share of robots trapped); skills trained {args.episodes} x "
          f"{args.steps} steps, seeds 0-{args.seeds - 1}; tests {args.robots} robots x {args.test_steps} steps each")
    with ProcessPoolExecutor(2) as pool:
        for variant in args.reward or ["level"]:
            for gamma in args.gamma or [0.9, 0.97]:
                jobs = [(t, variant, gamma, s, args.episodes, args.steps) for t in ("C1", "p1", "p3") for s in seeds]
                skills = list(pool.map(train, jobs))
                groups = [skills[i * args.seeds:(i + 1) * args.seeds] for i in range(3)] + [[RANDOM]]
                results = list(pool.map(test, [(variant, g, args.robots, args.test_steps) for g in groups]))
                random = results[3][0][0]
                scratch = float(np.mean([m for m, _ in results[0]]))
                print(f"reward {variant}, gamma {gamma}: random {random:.3f}")
                for name, rows in zip(("C1 scratch", "p1 alone", "p3 alone"), results):
                    mean = float(np.mean([m for m, _ in rows]))
                    norm = "" if name == "C1 scratch" else f"   normalized {(mean - random) / (scratch - random):.2f}"
                    cells = ", ".join(f"{m:.3f} ({t:.2f})" for m, t in rows)
                    print(f"  {name:10s} mean {mean:6.3f}{norm}   per seed: {cells}")
                ahead = ", ".join(f"{forward_on_black(p):.3f}" for p in groups[0])
                print(f"  C1 scratch P(forward | IR quiet, all black) per seed: {ahead}")


if __name__ == "__main__":
    main()
