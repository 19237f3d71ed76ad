"""Averaging skills that were not trained from one initialization, with and without weight matching.

Method 1 averages parameters, which works for skills grown from one initial network (the paper's and our
default: every primitive trained with seed i starts from the same network). Skills from different seeds put
different hidden units in each position; weight matching (Ainsworth et al., 2023) permutes each constituent's
hidden units to match the first's before averaging. This composes C1, C3 and C4 three ways, trial by trial:
from same-seed primitives (m1), from primitives of different seeds (constituent k of trial i has seed
i + k, mod the trials) averaged plainly, and the same after weight matching; each tested in Test_Arena_4 on
the compound's reward, normalized with the scratch and random policies of ``lifelong experiment`` at the same
scale (the same tags and test seeds).

Backs: docs/composition.md, "Skills from different seeds".

Run (after ``lifelong --db out/quick.db experiment table3 --scale quick`` or ``experiment finetune``):
    python studies/weight_matching.py out/quick.db --scale quick
"""

from __future__ import annotations

import argparse
import warnings

from lifelong import Library
from lifelong.experiments import CompoundKey, Experiment, Group, RunTag, over_scratch, scale_named, summary
from lifelong.representation import FULL

COMPOUNDS = ("C1", "C3", "C4")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="quick")
    args = parser.parse_args()
    lib = Library(args.db)
    exp = Experiment(lib, scale_named(args.scale), "process", None)
    s = exp.scale
    trials = range(s.trials)

    def primitive(task: str, trial: int) -> int:
        sid = lib.skill_id_by_tag(str(RunTag.primitive(s.name, task, True, FULL, trial)))
        if sid is None:
            raise SystemExit(f"no {RunTag.primitive(s.name, task, True, FULL, trial)} in {args.db}: run the "
                             "experiment first (see the docstring)")
        return sid

    groups: dict[CompoundKey, Group] = {}
    for c in COMPOUNDS:
        parts = lib.task(c).constituent_names
        groups[CompoundKey(c, "scratch", "scratch")] = Group(
            c, [lib.skill_id_by_tag(str(RunTag.scratch(s.name, c, i))) for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        for label, method, shift in (("m1, same seeds", "1", 0), ("m1, different seeds", "1", 1),
                                     ("weight matching, different seeds", "weight-matching", 1)):
            skills = []
            for i in trials:
                tag = str(RunTag(s.name, c, f"seeds-{shift}-{method}", i))
                sid = lib.skill_id_by_tag(tag)
                if sid is None:
                    sources = [primitive(p, (i + k * shift) % s.trials) for k, p in enumerate(parts)]
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")  # the shared-init warning is the point here
                        sid = lib.compose_skills(c, sources, method, tag=tag)
                skills.append(sid)
            groups[CompoundKey(c, "variant", label)] = Group(c, skills)
    tested = {key: summary(rewards) for key, rewards in exp.test(groups).items()}
    print(f"scale {s.name}: normalized (x - random) / (scratch - random) in Test_Arena_4, {s.trials} trials")
    for c in COMPOUNDS:
        cells = [f"{key.label} {over_scratch(tested, c, v['mean']):.2f}"
                 for key, v in tested.items() if key.task == c and key.role == "variant"]
        print(f"  {c}: " + "; ".join(cells))


if __name__ == "__main__":
    main()
