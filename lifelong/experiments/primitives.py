"""Table II: p1-p3 trained in their scaffolds vs in Test_Arena_4, with representations #1 and #2."""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from lifelong.arenas.robot_files import EPUCK
from lifelong.experiments.keys import Group, PrimitiveKey, RunTag
from lifelong.experiments.runner import Experiment
from lifelong.experiments.scales import scale_named
from lifelong.experiments.stats import one_sided_mwu, summary
from lifelong.library import Library
from lifelong.representation import FULL, TASK_SPECIFIC


def table2(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
           gamma: float | None = None, *, learner: str | None = None, robot: str = EPUCK) -> dict:
    """p1-p3 x {scaffolded, non-scaffolded Test_Arena_4} x {representation #1, #2}, as the paper frames it:
    average training reward per episode, Mann-Whitney on the per-episode points averaged over trials
    (H0: non-scaffolded >= scaffolded), plus each skill tested in Test_Arena_4 on the same seeds."""
    exp, start = Experiment(lib, scale_named(scale, gamma, learner, robot), executor, workers), time.perf_counter()
    s, primitives = exp.scale, exp.suite.primitives
    keys = [PrimitiveKey(p, scaffolded, rep) for p in primitives for rep in (FULL, TASK_SPECIFIC)
            for scaffolded in (True, False)]
    runs = {key: [exp.run(RunTag.primitive(s.name, key.task, key.scaffolded, key.representation, i),
                          key.representation, key.scaffolded) for i in range(s.trials)] for key in keys}
    # train in the order the runs were always stored in (representation, then scaffold, then task)
    order = [r for rep in (FULL, TASK_SPECIFIC) for scaf in (True, False) for p in primitives
             for r in runs[PrimitiveKey(p, scaf, rep)]]
    ids = exp.train(order)
    tested = exp.test({key: Group(key.task, [ids[tag] for tag, _ in runs[key]]) for key in keys})

    def curves(key: PrimitiveKey) -> np.ndarray:
        return np.array([lib.training_curve(ids[tag]) for tag, _ in runs[key]])

    rows = []
    for p in primitives:
        for rep in (FULL, TASK_SPECIFIC):
            scaf, non = PrimitiveKey(p, True, rep), PrimitiveKey(p, False, rep)
            on, off = summary(curves(scaf)), summary(curves(non))
            rows.append({"task": p, "representation": rep, "scaffolded": on, "non_scaffolded": off,
                         "mwu": one_sided_mwu(off["points"], on["points"]),
                         "test_scaffolded": summary(tested[scaf]), "test_non_scaffolded": summary(tested[non])})
    return {"experiment": "table2", "scale": asdict(s), "robot": robot, "rows": rows,
            "wall_time_s": time.perf_counter() - start}
