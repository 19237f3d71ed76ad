"""Two readings of "indifferent" and two of "opposed", on the skills of a finished `experiment kinds`.

docs/notes/2026-12-18-kinds.md: which reading of the issue's definition recovers the kinds the compounds were
built to be. For each AND compound, on the states its method-1 skills visit (two robots from the test seeds,
2,000 steps each, every trial), a constituent is indifferent where its policy is near uniform and either
(at rest) every feature it reads is 0 there, or (never vary, what lifelong.measure.compound_kinds ships) its
features never vary over the visits; a pair is opposed where one's best action is the other's worst (one-sided,
shipped) or both ways (mutual).

    lifelong --db out/kinds.db experiment kinds --scale quick
    python studies/kinds_readings.py out/kinds.db --scale quick
"""

from __future__ import annotations

import argparse

import numpy as np

import lifelong
from lifelong.experiments.keys import RunTag
from lifelong.experiments.kinds import KIND_STEPS, built_as
from lifelong.experiments.runner import EVAL_SEED
from lifelong.experiments.scales import scale_named
from lifelong.measure.compound_kinds import UNIFORM_ENTROPY, kind_of, normalized_entropy, outputs
from lifelong.measure.diagnostics import rollout
from lifelong.profiles.epuck_kinds import register_rewards

READINGS = {"at rest, one-sided": ("rest", "one"), "never vary, one-sided (shipped)": ("vary", "one"),
            "never vary, mutual": ("vary", "mutual"), "at rest, mutual": ("rest", "mutual")}


def preferences(policy, states, features) -> dict:
    x, out = outputs(policy, states, features)
    uniform = normalized_entropy(out) >= UNIFORM_ENTROPY
    return {"best": out.argmax(1), "worst": out.argmin(1), "rest": uniform | np.all(x == 0, axis=1),
            "vary": uniform | bool(np.all(x == x[:1], axis=0).all())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="quick")
    args = parser.parse_args()
    register_rewards()
    lib, scale = lifelong.Library(args.db), scale_named(args.scale)
    print("| compound | built as | " + " | ".join(READINGS) + " |")
    print("| --- | --- |" + " --- |" * len(READINGS))
    for task, built in built_as().items():
        spec = lib.task(task)
        if spec.kind != "and" or lib.skill_id_by_tag(str(RunTag.composed(scale.name, task, "m1", 0))) is None:
            continue
        shares = {name: [] for name in READINGS}
        for i in range(scale.trials):
            m1 = lib.skill_id_by_tag(str(RunTag.composed(scale.name, task, "m1", i)))
            states, features, *_ = rollout(spec, lib.policy(m1), spec.resolve_arena(None), 2,
                                           min(scale.test_steps, KIND_STEPS), EVAL_SEED)
            a, b = (preferences(lib.policy(lib.skill_id_by_tag(str(RunTag.primitive(scale.name, p, True, 1, i)))),
                                states, features) for p in spec.constituent_names)
            agree = a["best"] == b["best"]
            for name, (idle, opposition) in READINGS.items():
                one = (a["best"] == b["worst"]) | (b["best"] == a["worst"])
                both = (a["best"] == b["worst"]) & (b["best"] == a["worst"])
                opposed = ~agree & (one if opposition == "one" else both)
                indifferent = a[idle] | b[idle]
                shares[name].append(((agree & ~indifferent).mean(), (opposed & ~indifferent).mean()))
        cells = []
        for values in shares.values():
            agree, opposed = np.mean(values, axis=0)
            cells.append(f"{kind_of(agree, opposed, 1 - agree - opposed)} ({agree:.2f} / {opposed:.2f})")
        print(f"| {task} | {built} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
