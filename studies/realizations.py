"""The spread of Table III over realizations: the same experiment from other seeds (``--first-seed``).

    lifelong --db out/t3paper_r0.db experiment table3 --scale paper --json > out/t3paper_r0.json
    lifelong --db out/t3paper_r10.db experiment table3 --scale paper --first-seed 10 --json > out/t3paper_r10.json
    lifelong --db out/t3paper_r20.db experiment table3 --scale paper --first-seed 20 --json > out/t3paper_r20.json
    python studies/realizations.py out/t3paper_r0.json out/t3paper_r10.json out/t3paper_r20.json

Prints a Markdown table: each compound's normalized score, (x - random) / (scratch - random), per policy and
realization, with their mean and range, and the best zero-shot operator of each realization.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def rows(results: list[dict]) -> list[str]:
    names = [r["scale"]["name"] for r in results]
    lines = ["| compound | policy | " + " | ".join(names) + " | mean | range |",
             "| --- | --- | " + " | ".join("---" for _ in names) + " | --- | --- |"]
    for i, row in enumerate(results[0]["rows"]):
        task = row["task"]
        per = [r["rows"][i] for r in results]
        assert all(p["task"] == task for p in per), "the results hold other compounds"
        policies = [*row["variants"], "best constituent"]
        for policy in policies:
            values = [p["best_constituent_over_random_ratio"] if policy == "best constituent"
                      else p["variants"].get(policy, {}).get("over_random_ratio") for p in per]
            if any(v is None for v in values):
                continue
            lines.append(f"| {task} | {policy} | " + " | ".join(f"{v:.2f}" for v in values)
                         + f" | {sum(values) / len(values):.2f} | {min(values):.2f}–{max(values):.2f} |")
        best = []
        for p in per:
            zero_shot = {k: v["over_random_ratio"] for k, v in p["variants"].items() if "fine-tune" not in k}
            top = max(zero_shot, key=zero_shot.get)
            best.append(f"{top} {zero_shot[top]:.2f}")
        lines.append(f"| {task} | **best zero-shot** | " + " | ".join(best) + " | | |")
    return lines


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    print("\n".join(rows([json.loads(Path(p).read_text()) for p in sys.argv[1:]])))
