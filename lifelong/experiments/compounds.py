"""Table III: C1-C4 composed from primitives (every registered operator, and method 1 fine-tuned) vs learned
from scratch, all tested in Test_Arena_4 next to each constituent alone and a random policy."""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from lifelong.agents.config import Budget
from lifelong.arenas.robot_files import EPUCK
from lifelong.composition import operators_for
from lifelong.experiments.keys import CompoundKey, Group, RunTag
from lifelong.experiments.runner import EVAL_SEED, Experiment
from lifelong.experiments.scales import scale_named
from lifelong.experiments.stats import one_sided_mwu, over_random, summary
from lifelong.library import Library
from lifelong.representation import FULL, TASK_SPECIFIC
from lifelong.rooms.training import FineTuneRun

FINE_TUNE_SHARES = (0.1, 0.2)
"""Fine-tuning budgets of the method-1 skill, as shares of the scratch budget's episodes."""
FINE_TUNED = "m1"
"""The label of the operator whose skills are fine-tuned."""


def table3(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
           gamma: float | None = None, *, learner: str | None = None, robot: str = EPUCK) -> dict:
    """C1-C4 learned from scratch in their training arenas vs composed from primitives learned in their
    scaffolds (every registered operator), all tested in Test_Arena_4 on the same seeds, with a random policy,
    each constituent alone and the method-1 skill fine-tuned with 10 % and 20 % of the scratch budget.
    Mann-Whitney as the paper frames it (H1: the policy scores lower than scratch)."""
    exp, start = Experiment(lib, scale_named(scale, gamma, learner, robot), executor, workers), time.perf_counter()
    s, trials = exp.scale, range(exp.scale.trials)
    compounds, tuning = exp.suite.compounds, exp.suite.fine_tuning
    prim = exp.primitives(None, (FULL, TASK_SPECIFIC))
    scratch = exp.scratch(compounds)
    refused: dict[tuple[str, str], str] = {}  # an operator that cannot compose these skills is a finding, not a stop
    ops = operators_for("and")
    composed = exp.composed_many([(c, op) for c in compounds for op in ops], prim, refused)
    groups: dict[CompoundKey, Group] = {}
    for c in compounds:
        parts = lib.task(c).constituent_names
        groups[CompoundKey(c, "scratch", "scratch")] = Group(c, [scratch[RunTag.scratch(s.name, c, i)] for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        for p in parts:
            groups[CompoundKey(c, "alone", f"{p} alone")] = Group(
                c, [prim[RunTag.primitive(s.name, p, True, FULL, i)] for i in trials])
        for op in ops:
            if (c, op.label) not in refused:
                groups[CompoundKey(c, "variant", op.label)] = Group(c, composed[(c, op.label)])
    todo = []
    for c in compounds:
        for share in FINE_TUNE_SHARES:
            episodes = max(1, round(share * s.episodes))
            for i, base in enumerate(groups[CompoundKey(c, "variant", FINE_TUNED)].skills):
                tag = exp.tag(RunTag.fine_tuned(s.name, c, share, i, tuning.suffix))
                if lib.skill_id_by_tag(tag) is None:
                    todo.append(FineTuneRun(base, Budget(episodes, s.steps), s.seed(i), tag, tuning))
    lib.fine_tune_many(todo, executor, workers)
    for c in compounds:
        for share in FINE_TUNE_SHARES:
            tags = [exp.tag(RunTag.fine_tuned(s.name, c, share, i, tuning.suffix)) for i in trials]
            groups[CompoundKey(c, "variant", f"{FINE_TUNED} + fine-tune {share:.0%}")] = Group(
                c, [lib.skill_id_by_tag(t) for t in tags])
    tested = {key: summary(rewards) for key, rewards in exp.test(groups).items()}
    rows = []
    for c in compounds:
        mine = {key: value for key, value in tested.items() if key.task == c}
        scr, rand = tested[CompoundKey(c, "scratch", "scratch")], tested[CompoundKey(c, "random", "random")]
        alone = {key.label: value for key, value in mine.items() if key.role == "alone"}
        best_alone = max(alone.values(), key=lambda x: x["mean"])
        variants = {key.label: value | {
            "mwu": one_sided_mwu(scr["points"], value["points"]),
            "ratio": value["mean"] / scr["mean"] if scr["mean"] else None,
            "over_random_ratio": over_random(value["mean"], scr["mean"], rand["mean"])}
            for key, value in mine.items() if key.role == "variant"}
        curves = [lib.training_curve(k) for k in groups[CompoundKey(c, "scratch", "scratch")].skills]
        rows.append({"task": c, "constituents": list(lib.task(c).constituent_names),
                     "scratch_training": summary(np.array(curves)), "scratch": scr, "random": rand, "alone": alone,
                     "variants": variants,
                     "refused": {label: reason for (task, label), reason in refused.items() if task == c},
                     "seeds": [EVAL_SEED + s.seed(i) for i in trials],
                     "skills": {key.label: groups[key].skills for key in groups if key.task == c},
                     "best_constituent_over_random_ratio": over_random(best_alone["mean"], scr["mean"],
                                                                       rand["mean"])})
    return {"experiment": "table3", "scale": asdict(s), "robot": robot, "rows": rows,
            "wall_time_s": time.perf_counter() - start}
