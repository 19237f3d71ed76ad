"""Measure the plugin's primitives and compounds at the quick budget, in a knowledge base of their own.

Primitives (p4-p6): skills trained at 20 x 5,000 steps with seeds 0..S-1, each tested on unseen seeds (trials
from seed 10,000, 5 x 2,000 steps) in its scaffold arena, against the random policy and the scripted expert on
the same seeds. The bar: (learned - random) / (expert - random) >= 0.8.

Compounds (C5-C7): a skill learned from scratch for the compound, the constituents' skills and their method-1
composition (seed by seed), all tested in the compound's test arena on the compound's reward, normalized as
(x - random) / (scratch - random). Really compound: the best single constituent scores <= 0.8.

Run (from the repository root): python examples/plugins/lifelong-extras/measure.py --db out/extras.db
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # run from a checkout without installing the plugin

import lifelong_extras  # noqa: E402  (registers the rewards and arenas)
from lifelong.arenas import EPuckVectorEnv  # noqa: E402
from lifelong_extras.experts import EXPERTS  # noqa: E402

from lifelong import Budget, Library  # noqa: E402

TEST = {"episodes": 5, "steps": 2000, "seed": 10_000}


def expert_score(lib: Library, task: str, trials: int) -> list[float]:
    """The scripted expert's mean episode reward per trial, on the seeds the skills are tested on."""
    spec = lib.task(task)
    starts = [TEST["seed"] + i for i in range(trials)]
    env = EPuckVectorEnv(trials, spec.resolve_arena(), reward_fn=spec.reward_function())
    env.reset(seed=starts)
    totals = np.zeros(trials)
    for _ in range(TEST["episodes"] * TEST["steps"]):
        _, rewards, *_ = env.step(EXPERTS[task](env.last_readings))
        totals += rewards
    return (totals / TEST["episodes"]).tolist()


def mean(xs) -> float:
    return float(np.mean(xs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default="out/extras.db")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--trials", type=int, default=5, help="test trials per skill")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    lib = Library(args.db)
    lib.add_builtin_tasks()
    for name in (*lifelong_extras.PRIMITIVES, *lifelong_extras.COMPOUNDS):
        lib.add_task_file(lifelong_extras.task_file(name), exist_ok=True)
    budget = Budget(args.episodes, args.steps)
    out: dict = {"primitives": {}, "compounds": {}}

    def trained(task: str) -> list[int]:
        """The task's skills for seeds 0..S-1, in seed order (trained once; a rerun reuses them)."""
        return lib.train(task, budget=budget, trials=args.seeds, reuse=True)

    def scores(skills: list[int], task: str) -> list[float]:
        return [mean(lib.evaluate(s, task=task, trials=args.trials, **TEST).per_trial) for s in skills]

    for task in lifelong_extras.PRIMITIVES:
        skills = scores(trained(task), task)
        rand = mean(lib.evaluate_random(task, trials=args.trials, **TEST).per_trial)
        expert = mean(expert_score(lib, task, args.trials))
        out["primitives"][task] = {"random": rand, "learned": skills, "expert": expert,
                                   "of_expert": (mean(skills) - rand) / (expert - rand)}
    for task in lifelong_extras.COMPOUNDS:
        spec = lib.task(task)
        scratch = mean(scores(trained(task), task))
        rand = mean(lib.evaluate_random(task, trials=args.trials, **TEST).per_trial)
        parts = {c: trained(c) for c in spec.constituent_names}
        singles = {c: mean(scores(ids, task)) for c, ids in parts.items()}
        composed = [lib.compose_skills(task, [parts[c][seed] for c in spec.constituent_names], method="1")
                    for seed in range(args.seeds)]  # each seed's constituents: one shared initialization
        m1 = mean(scores(composed, task))
        norm = {k: (v - rand) / (scratch - rand) for k, v in {**singles, "m1": m1}.items()}
        out["compounds"][task] = {"random": rand, "scratch": scratch, "singles": singles, "m1": m1,
                                  "normalized": norm, "best_single": max(norm[c] for c in singles)}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"primitives, {args.seeds} seeds x {args.episodes} x {args.steps} steps, tested {args.trials} trials x "
          f"{TEST['episodes']} x {TEST['steps']} in the scaffold (mean episode reward)")
    for task, r in out["primitives"].items():
        print(f"  {task}: random {r['random']:8.1f}  learned {mean(r['learned']):8.1f} "
              f"({', '.join(f'{x:.1f}' for x in r['learned'])})  expert {r['expert']:8.1f}  "
              f"(learned - random) / (expert - random) = {r['of_expert']:.2f}")
    print("compounds, normalized (x - random) / (scratch - random) in their test arenas")
    for task, r in out["compounds"].items():
        singles = ", ".join(f"{c} alone {r['normalized'][c]:.2f}" for c in r["singles"])
        verdict = "compound" if r["best_single"] <= 0.8 else "NOT compound"
        print(f"  {task}: random {r['random']:.1f}, scratch {r['scratch']:.1f}; {singles}; "
              f"m1 {r['normalized']['m1']:.2f}; best single {r['best_single']:.2f} -> {verdict}")


if __name__ == "__main__":
    main()
