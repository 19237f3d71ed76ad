"""Which optimizer settings make fine-tuning a composed start cheap: the first 1-2 % of scratch's steps.

Fine-tuning a composed skill restarts the optimizer. RMSprop's second-moment estimate starts at zero, so its
first updates are sign-like steps of ``lr / sqrt(1 - alpha^k)``: 10x the learning rate at the first update,
still 2.4x at the twentieth, which is all a 2 % budget has at the paper scale (20 updates of 32 robots x 32
steps). This study fine-tunes method 1's C1, C3 and C4 skills with several settings for 1 % and 2 % of
scratch's 1M steps, next to scratch with the same steps, all on the same seeds, tested in Test_Arena_4.

Run (trains its own primitives and scratch skills at the paper scale; 2-3 min on 2 cores), as docs/results.md:
    python studies/fine_tune_settings.py out/ft_settings.db --trials 5 --settings default "rmsprop lr 3e-3" \
        "rmsprop lr 1e-3" "adam lr 1e-2" "adam lr 3e-3"
    python studies/fine_tune_settings.py out/ft_settings.db --trials 10 --settings default "lr 2e-2" "lr 3e-2" \
        "n_steps 8" "n_steps 16" "n_steps 8, lr 2e-2"
"""

from __future__ import annotations

import argparse
import dataclasses

from lifelong import Library
from lifelong.agents.a2c import Budget
from lifelong.composition import operator
from lifelong.experiments import CompoundKey, Experiment, Group, RunTag, over_random, scale_named, summary
from lifelong.representation import FULL
from lifelong.training import FineTuneRun, TrainRun

COMPOUNDS = ("C1", "C3", "C4")
FRACTIONS = (0.01, 0.02)
SETTINGS = {  # label -> A2CConfig fields replaced for fine-tuning
    "default": {},
    "rmsprop lr 3e-3": {"learning_rate": 0.003},
    "rmsprop lr 1e-3": {"learning_rate": 0.001},
    "adam lr 1e-2": {"optimizer": "adam"},
    "adam lr 3e-3": {"optimizer": "adam", "learning_rate": 0.003},
    "lr 2e-2": {"learning_rate": 0.02},
    "lr 3e-2": {"learning_rate": 0.03},
    "n_steps 8": {"n_steps": 8},
    "n_steps 16": {"n_steps": 16},
    "n_steps 8, lr 2e-2": {"n_steps": 8, "learning_rate": 0.02},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="paper", help="the experiment scale to train and test at")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--test-episodes", type=int, default=5)
    parser.add_argument("--settings", nargs="*", default=list(SETTINGS), help="labels of SETTINGS to run")
    args = parser.parse_args()
    lib = Library(args.db)
    scale = dataclasses.replace(scale_named(args.scale), trials=args.trials, test_episodes=args.test_episodes)
    exp = Experiment(lib, scale, "process", None)
    s, trials, total = exp.scale, range(exp.scale.trials), exp.scale.episodes * exp.scale.steps
    prim = exp.train([exp.run(RunTag.primitive(s.name, p, True, FULL, i), FULL) for p in ("p1", "p2", "p3")
                      for i in trials])
    scratch = exp.train([exp.run(RunTag.scratch(s.name, c, i), FULL) for c in COMPOUNDS for i in trials])
    m1 = exp.composed_many([(c, operator("1")) for c in COMPOUNDS], prim)
    jobs, tags = [], []
    for c in COMPOUNDS:
        for label, changes in ((k, SETTINGS[k]) for k in args.settings):
            for f in FRACTIONS:
                for i, base in enumerate(m1[(c, "m1")]):
                    tag = exp.tag(RunTag(s.name, c, f"ft-{label}-{f:.0%}", i))
                    if lib.skill_id_by_tag(tag) is None:
                        job = lib._trainer.fine_tune_job(FineTuneRun(base, Budget(1, max(1, round(f * total))), i, tag))
                        jobs.append(dataclasses.replace(job, config=dataclasses.replace(job.config, **changes)))
                        tags.append(base)
    lib._trainer.run(jobs, "process", None, "fine-tuned", [[(b, "fine-tuned-from")] for b in tags])
    for f in FRACTIONS:
        budget = Budget(1, max(1, round(f * total)))
        lib.train_tagged([TrainRun(exp.tag(RunTag(s.name, c, f"scratch-{f:.0%}", i)), c, FULL, True, i)
                          for c in COMPOUNDS for i in trials], budget, "process", None, s.config)
    groups: dict[CompoundKey, Group] = {}
    for c in COMPOUNDS:
        groups[CompoundKey(c, "scratch", "scratch")] = Group(c, [scratch[RunTag.scratch(s.name, c, i)] for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        groups[CompoundKey(c, "variant", "m1 @ 0%")] = Group(c, m1[(c, "m1")])
        for f in FRACTIONS:
            groups[CompoundKey(c, "variant", f"scratch @ {f:.0%}")] = Group(
                c, [lib.skill_id_by_tag(exp.tag(RunTag(s.name, c, f"scratch-{f:.0%}", i))) for i in trials])
            for label in args.settings:
                groups[CompoundKey(c, "variant", f"m1, {label} @ {f:.0%}")] = Group(
                    c, [lib.skill_id_by_tag(exp.tag(RunTag(s.name, c, f"ft-{label}-{f:.0%}", i))) for i in trials])
    tested = {key: summary(rewards) for key, rewards in exp.test(groups).items()}
    print(f"normalized (x - random) / (scratch - random), Test_Arena_4, {s.trials} trials x "
          f"{s.test_episodes} x {s.test_steps} steps")
    labels = [k.label for k in groups if k.task == COMPOUNDS[0] and k.role == "variant"]
    print(f"| start | {' | '.join(COMPOUNDS)} |\n| --- |{' --- |' * len(COMPOUNDS)}")
    for label in labels:
        cells = []
        for c in COMPOUNDS:
            scr, rand = tested[CompoundKey(c, "scratch", "scratch")], tested[CompoundKey(c, "random", "random")]
            value = tested[CompoundKey(c, "variant", label)]["mean"]
            cells.append(f"{over_random(value, scr['mean'], rand['mean']):.2f}")
        print(f"| {label} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
