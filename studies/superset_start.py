"""Does a start from a superset compound fine-tune C3 within 2 % of scratch's steps? No.

C3 = p1 AND p2; the paper's knowledge base also holds p3 and C4 = p1 AND p2 AND p3, whose skills follow the
blue robot among obstacles too. Starts for C3 tried here, each fine-tuned on C3 (in its training arena,
Test_Arena_3) and tested on C3's reward, next to method 1 over C3's own constituents:
- method 1 over all three primitives (C4's composed skill), fine-tuned on C3 for 1 % and 2 %;
- C4's skills as they are: learned from scratch on C4 (1M steps), and C4's composed skill fine-tuned on C4
  for 1 %; the latter then fine-tuned on C3 for 1 % (2 % of fine-tuning in all).
C4 trains in Test_Arena_4, the compounds' test arena, so the C4 skills have seen it: they are also tested in
Test_Arena_3, C3's training arena, which they have not.

Run on the database of studies/fine_tune_settings.py (its default label stored):
    python studies/superset_start.py out/ft_settings20.db --trials 20 --test-episodes 10
"""

from __future__ import annotations

import argparse
import dataclasses

from lifelong import Library
from lifelong.agents.config import Budget
from lifelong.composition import operator
from lifelong.experiments import CompoundKey, Experiment, Group, RunTag, over_scratch, scale_named, summary
from lifelong.rooms.training import FineTuneRun, FineTuning

ARENAS = ("Test_Arena_4", "Test_Arena_3")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="paper")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--test-episodes", type=int, default=5)
    parser.add_argument("--per-trial", action="store_true")
    args = parser.parse_args()
    lib = Library(args.db)
    scale = dataclasses.replace(scale_named(args.scale), trials=args.trials, test_episodes=args.test_episodes)
    exp = Experiment(lib, scale, "process", None)
    s, trials, total = exp.scale, range(exp.scale.trials), exp.scale.episodes * exp.scale.steps
    prim, scratch = exp.primitives(), exp.scratch(("C3", "C4"))
    m1 = exp.composed_many([(c, operator("1")) for c in ("C3", "C4")], prim)
    one, two = (Budget(1, max(1, round(f * total))) for f in (0.01, 0.02))

    def fine_tune(bases: list[int], on: str, label: str, budget: Budget) -> list[int]:
        """Each base fine-tuned on task ``on`` (in its training arena) with the trial's seed, stored as an
        ``on`` skill; what is stored already is reused."""
        tags = [exp.tag(RunTag(s.name, on, label, i)) for i in trials]
        jobs, parents, task = [], [], lib.task(on)
        for i, (base, tag) in enumerate(zip(bases, tags)):
            if lib.skill_id_by_tag(tag) is None:
                # the skills' own settings, as fine_tune_settings' "default" (whose tags it reuses)
                job = lib.trainer.fine_tune_job(FineTuneRun(base, budget, i, tag, FineTuning()))
                jobs.append(dataclasses.replace(job, task=task))
                parents.append([(base, "fine-tuned-from")])
        if jobs:
            lib.trainer.run(jobs, "process", None, "fine-tuned", parents)
        return [lib.skill_id_by_tag(tag) for tag in tags]

    c3_m1_2 = fine_tune(m1[("C3", "m1")], "C3", "ft-default-2%", two)  # fine_tune_settings' tag: reused
    c4_m1_1 = fine_tune(m1[("C4", "m1")], "C4", "ft-default-1%", one)
    variants = {
        "m1(p1,p2) @ 0%": m1[("C3", "m1")],
        "m1(p1,p2) + 2% on C3": c3_m1_2,
        "m1(p1,p2,p3) @ 0%": m1[("C4", "m1")],
        "m1(p1,p2,p3) + 1% on C3": fine_tune(m1[("C4", "m1")], "C3", "super-m1-1%", one),
        "m1(p1,p2,p3) + 2% on C3": fine_tune(m1[("C4", "m1")], "C3", "super-m1-2%", two),
        "C4 from scratch, on C4 @ 0%": [scratch[RunTag.scratch(s.name, "C4", i)] for i in trials],
        "m1 + 1% on C4, @ 0%": c4_m1_1,
        "m1 + 1% on C4 + 1% on C3": fine_tune(c4_m1_1, "C3", "super-c4-1%-1%", one),
    }
    groups = {CompoundKey("C3", "scratch", "scratch"): Group("C3", [scratch[RunTag.scratch(s.name, "C3", i)]
                                                                   for i in trials]),
              CompoundKey("C3", "random", "random"): Group("C3", [None] * s.trials),
              **{CompoundKey("C3", "variant", label): Group("C3", ids) for label, ids in variants.items()}}
    for arena in ARENAS:
        rewards = exp.test(groups, arena)
        tested = {key: summary(r) for key, r in rewards.items()}
        print(f"\nC3's reward in {arena}, {s.trials} trials x {s.test_episodes} x {s.test_steps} steps, normalized"
              f" (x - random) / (scratch - random)")
        for key in groups:
            if key.role == "variant":
                line = f"{key.label:30s} {over_scratch(tested, 'C3', tested[key]['mean']):6.2f}"
                if args.per_trial:
                    line += "  " + " ".join(f"{over_scratch(tested, 'C3', r.mean()):.2f}" for r in rewards[key])
                print(line)


if __name__ == "__main__":
    main()
