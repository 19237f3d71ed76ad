"""A short run whose every bit is fixed: p1 and p3 trained, C1 composed (method 1, and by arbitration) and
fine-tuned, C1 evaluated, and a Burger skill (b1: PPO, a Gaussian head, the lidar) trained; then the Burger's
whole path: b1 and b3 from one initialization, B1 composed by every operator that takes Gaussian skills of
representation #1 (method 1, task arithmetic, the ensemble, the product of experts), method 1's fine-tuned,
one ``solve`` of B1 (each step's action, method and steps), and B1 evaluated acting by the mean and drawing.

Prints the actors' sha256, the evaluations' rewards and the solve's path as JSON. The same seeds must print the
same on every x86-64 CPU (``tests/lifelong/test_reproducibility.py`` holds them to the values it stores, and
runs this under settings that make one machine compute as another would: docs/reproducibility.md).

    python studies/golden_run.py [DB]
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from lifelong import Budget, Check, Library, Limits

BURGER_OPERATORS = ("1", "task-arithmetic", "ensemble", "product-of-experts")


def golden(db: str) -> dict[str, str]:
    with Library(db) as lib:
        p1, _ = lib.train_many(["p1", "p3"], Budget(2, 4096), executor="inline")
        c1 = lib.compose("C1", method="1")
        tuned = lib.fine_tune(c1, Budget(1, 4096))
        arbitration = lib.compose("C1", method="arbitration")
        evaluation = lib.evaluate(c1, trials=2, episodes=1, steps=1000)
        (b1,) = lib.train_many(["b1"], Budget(1, 4096), executor="inline")
        skills = {"p1": p1, "C1": c1, "C1 fine-tuned": tuned, "C1 arbitration": arbitration, "b1": b1}
        pair = lib.train_many(["b1", "b3"], Budget(1, 4096), seed=1, executor="inline")
        skills |= {"b1 seed 1": pair[0], "b3 seed 1": pair[1]}
        skills |= {f"B1 {op}": lib.compose_skills("B1", pair, op) for op in BURGER_OPERATORS}
        skills["B1 1 fine-tuned"] = lib.fine_tune(skills["B1 1"], Budget(1, 4096))
        solved = lib.solve("B1", target_reward=1e9, check=Check(2, 1, 200), limits=Limits(2048, 8192),
                           executor="inline")
        by_mean = lib.evaluate(skills["B1 1"], trials=2, episodes=1, steps=200)
        drawn = lib.evaluate(skills["B1 1"], trials=2, episodes=1, steps=200, deterministic=False)
        return {name: lib.store.skill_info(skill).actor_sha256 for name, skill in skills.items()} | {
            "C1 evaluation": repr(evaluation.per_trial), "B1 evaluation, mean": repr(by_mean.per_trial),
            "B1 evaluation, drawn": repr(drawn.per_trial),
            "B1 solve": repr([(h.action, h.method, h.steps) for h in solved.history])}


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as folder:
        print(json.dumps(golden(sys.argv[1] if len(sys.argv) > 1 else str(Path(folder) / "golden.db")), indent=1))
