"""A short run whose every bit is fixed: p1 and p3 trained, C1 composed (method 1, and by arbitration) and
fine-tuned, C1 evaluated, and a Burger skill (b1: PPO, a Gaussian head, the lidar) trained.

Prints the actors' sha256 and the evaluation's reward as JSON. The same seeds must print the same on every
x86-64 CPU (``tests/lifelong/test_reproducibility.py`` holds them to the values it stores, and runs this under
settings that make one machine compute as another would: docs/reproducibility.md).

    python studies/golden_run.py [DB]
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from lifelong import Budget, Library


def golden(db: str) -> dict[str, str]:
    with Library(db) as lib:
        p1, _ = lib.train_many(["p1", "p3"], Budget(2, 4096), executor="inline")
        c1 = lib.compose("C1", method="1")
        tuned = lib.fine_tune(c1, Budget(1, 4096))
        arbitration = lib.compose("C1", method="arbitration")
        evaluation = lib.evaluate(c1, trials=2, episodes=1, steps=1000)
        (b1,) = lib.train_many(["b1"], Budget(1, 4096), executor="inline")
        skills = {"p1": p1, "C1": c1, "C1 fine-tuned": tuned, "C1 arbitration": arbitration, "b1": b1}
        return {name: lib.store.skill_info(skill).actor_sha256 for name, skill in skills.items()} | {
            "C1 evaluation": repr(evaluation.per_trial)}


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as folder:
        print(json.dumps(golden(sys.argv[1] if len(sys.argv) > 1 else str(Path(folder) / "golden.db")), indent=1))
