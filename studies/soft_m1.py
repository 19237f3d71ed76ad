"""Does a softer (or sharper) composed policy stay out of the traps? Method 1 with its logits divided by T.

``lifelong diagnose`` finds composed C1 robots stuck for thousands of steps at a few spots (turning in place by a
wall at a black region), and long tests count every step of it. A policy drawn at a higher temperature takes the
other actions now and then, which may break such loops at some cost in precision; a lower one undoes the
flattening that averaging logits of disagreeing skills causes. This study composes C1, C3
and C4 by method 1 from Table III's primitives, scales the actor's output layer by 1/T, and tests each at the
experiment's scale beside scratch and random (the same tags and test seeds, so their evaluations are reused).

Run (after ``lifelong --db out/t3paper.db experiment table3 --scale paper``):
    python studies/soft_m1.py out/t3paper.db --scale paper
"""

from __future__ import annotations

import argparse

from lifelong import Library
from lifelong.agents.networks import OUTPUT_BIAS, OUTPUT_WEIGHT
from lifelong.composition import Operator, method_1, register_operator
from lifelong.experiments import CompoundKey, Experiment, Group, RunTag, over_scratch, scale_named, summary
from lifelong.representation import FULL

COMPOUNDS = ("C1", "C3", "C4")
TEMPERATURES = (0.5, 0.7, 1.0, 1.5, 2.0, 3.0)
"""1.0 is method 1 itself: its row must match Table III's m1."""


def softened(temperature: float) -> Operator:
    def compose(parts, coefficients=None):
        composed = method_1(parts, coefficients)
        actor = {k: v / temperature if k in (OUTPUT_WEIGHT, OUTPUT_BIAS) else v for k, v in composed.actor.items()}
        return composed._replace(actor=actor)

    return Operator(f"m1-T{temperature:g}", f"m1-T{temperature:g}", compose, FULL,
                    f"method 1, its logits divided by {temperature:g}", shared_init=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="quick")
    parser.add_argument("--temperatures", type=float, nargs="*", default=TEMPERATURES)
    args = parser.parse_args()
    lib = Library(args.db)
    exp = Experiment(lib, scale_named(args.scale), "inline", None)
    s, trials = exp.scale, range(exp.scale.trials)
    prim = {}
    for p in ("p1", "p2", "p3"):
        for i in trials:
            tag = RunTag.primitive(s.name, p, True, FULL, i)
            prim[tag] = lib.skill_id_by_tag(str(tag))
            if prim[tag] is None:
                raise SystemExit(f"no {tag} in {args.db}: run the experiment first (see the docstring)")
    ops = [register_operator(softened(t)) for t in args.temperatures]
    composed = exp.composed_many([(c, op) for c in COMPOUNDS for op in ops], prim)
    exp.executor = "process"
    groups: dict[CompoundKey, Group] = {}
    for c in COMPOUNDS:
        groups[CompoundKey(c, "scratch", "scratch")] = Group(
            c, [lib.skill_id_by_tag(str(RunTag.scratch(s.name, c, i))) for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        for op in ops:
            groups[CompoundKey(c, "variant", op.label)] = Group(c, composed[(c, op.label)])
    tested = {key: summary(rewards) for key, rewards in exp.test(groups).items()}
    print(f"scale {s.name}: normalized (x - random) / (scratch - random) in Test_Arena_4, {s.trials} trials")
    print(f"| composition | {' | '.join(COMPOUNDS)} |\n| --- |{' --- |' * len(COMPOUNDS)}")
    for op in ops:
        cells = [f"{over_scratch(tested, c, tested[CompoundKey(c, 'variant', op.label)]['mean']):.2f}"
                 for c in COMPOUNDS]
        print(f"| {op.label} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
