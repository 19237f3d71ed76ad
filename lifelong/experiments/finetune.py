"""The cost of fine-tuning: for each compound and each operator used as a start, the test reward after
fine-tuning with 1 %, 2 %, 4 %, 6 % and 10 % of scratch's steps, beside skills learned from scratch with the
same steps, all on the same seeds; and the steps each start needs to reach 95 % of what scratch's full budget
reaches (normalized: (x − random) / (scratch − random) ≥ 0.95).

The primitives, the full scratch runs and the zero-shot compositions are Table III's runs (same tags): one
knowledge base serves both experiments, and whichever runs second trains only what the first did not.
"""

from __future__ import annotations

import time
from dataclasses import asdict

from lifelong.agents.config import A2CConfig, Budget
from lifelong.arenas.robot_files import EPUCK
from lifelong.composition import operator
from lifelong.experiments.keys import CompoundKey, Group, RunTag
from lifelong.experiments.runner import Experiment
from lifelong.experiments.scales import scale_named
from lifelong.experiments.stats import over_scratch, summary
from lifelong.library import Library
from lifelong.representation import FULL
from lifelong.rooms.training import FEW_ROBOTS, FineTuneRun, FineTuning, TrainRun

FRACTIONS = (0.01, 0.02, 0.04, 0.06, 0.10)
"""Fine-tuning budgets as fractions of scratch's steps."""
TARGET = 0.95
"""The default starts on a robot with continuous actions, where the distilling operators refuse."""


def _steps(fraction: float, total: int) -> int:
    return max(1, round(fraction * total))


def _distinct(fractions: tuple[float, ...], total: int, config: A2CConfig) -> tuple[list[float], list[float]]:
    """The fractions whose fine-tunings train different numbers of steps, and the share of ``total`` each
    trains: a learner trains whole rollouts (PPO on the Burger: 2,048 steps), so at the quick scale 1 % and 2 %
    of 100,000 steps are both one rollout, 2.05 %; the later one is kept, its share said as trained."""
    trained = {f: config.trained_steps(_steps(f, total)) for f in fractions}
    kept = [f for f in fractions if not any(g > f and trained[g] == trained[f] for g in fractions)]
    return kept, [trained[f] / total for f in kept]


def finetune_cost(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
                  gamma: float | None = None, starts: tuple[str, ...] | None = None,
                  fractions: tuple[float, ...] = FRACTIONS, settings: FineTuning | None = None, *,
                  learner: str | None = None, robot: str = EPUCK) -> dict:
    """The experiment of the module docstring; ``starts`` names operators (``lifelong compose --method``).
    ``settings`` sets the fine-tunings' robots and learning rate (``FineTuning()``: the skills' own); each
    setting's runs are stored under tags of their own. None: the robot's profile's (``suite.fine_tune_starts``
    and ``fine_tuning``: the e-puck's five operators and ``FEW_ROBOTS``; the Burger's four Gaussian ones and its
    skills' own settings)."""
    exp, start_time = Experiment(lib, scale_named(scale, gamma, learner, robot), executor, workers), time.perf_counter()
    s, trials = exp.scale, range(exp.scale.trials)
    compounds = exp.suite.compounds
    starts = starts or exp.suite.fine_tune_starts
    settings = settings or exp.suite.fine_tuning
    ops = [operator(name) for name in starts]
    total = s.episodes * s.steps
    fractions, shares = _distinct(fractions, total, settings.applied(s.config))
    reps = sorted({op.representation for op in ops} | {FULL})
    prim = exp.primitives(None, reps)
    scratch = exp.scratch(compounds)
    composed_all = exp.composed_many([(c, op) for c in compounds for op in ops], prim)
    groups: dict[CompoundKey, Group] = {}
    fine_tunes: list[FineTuneRun] = []

    def tuned(c: str, op_label: str, f: float, i: int) -> str:
        return exp.tag(RunTag(s.name, c, f"fine-tuned-{op_label}{settings.suffix}-{f:.0%}", i))

    for c in compounds:
        groups[CompoundKey(c, "scratch", "scratch")] = Group(c, [scratch[RunTag.scratch(s.name, c, i)] for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        for op in ops:
            composed = composed_all[(c, op.label)]
            groups[CompoundKey(c, "variant", f"{op.label} @ 0%")] = Group(c, composed)
            for f in fractions:
                for i, base in enumerate(composed):
                    tag = tuned(c, op.label, f, i)
                    if lib.skill_id_by_tag(tag) is None:
                        fine_tunes.append(FineTuneRun(base, Budget(1, _steps(f, total)), s.seed(i), tag, settings))
    lib.fine_tune_many(fine_tunes, executor, workers)
    for f in fractions:  # learning from scratch with the same steps, on the same seeds
        runs = [TrainRun(exp.tag(RunTag(s.name, c, f"scratch-{f:.0%}", i)), c, FULL, True, i)
                for c in compounds for i in trials]
        lib.train_tagged(runs, Budget(1, _steps(f, total)), executor, workers, s.config)
    for c in compounds:
        for f in fractions:
            groups[CompoundKey(c, "scratch", f"scratch @ {f:.0%}")] = Group(
                c, [lib.skill_id_by_tag(exp.tag(RunTag(s.name, c, f"scratch-{f:.0%}", i))) for i in trials])
            for op in ops:
                groups[CompoundKey(c, "variant", f"{op.label} @ {f:.0%}")] = Group(
                    c, [lib.skill_id_by_tag(tuned(c, op.label, f, i)) for i in trials])
    tested = {key: summary(rewards) for key, rewards in exp.test(groups).items()}
    rows = []
    for c in compounds:
        scr, rand = tested[CompoundKey(c, "scratch", "scratch")], tested[CompoundKey(c, "random", "random")]

        def normalized(label: str, role: str = "variant", c=c) -> float | None:
            return over_scratch(tested, c, tested[CompoundKey(c, role, label)]["mean"])

        curves = {op.label: [normalized(f"{op.label} @ {f:.0%}") for f in (0.0, *fractions)] for op in ops}
        curves["scratch"] = [0.0] + [normalized(f"scratch @ {f:.0%}", "scratch") for f in fractions]
        reach = {label: next((f for f, v in zip((0.0, *shares), curve) if v is not None and v >= TARGET), None)
                 for label, curve in curves.items()}
        rows.append({"task": c, "scratch": scr, "random": rand, "curves": curves, "reaches_target_at": reach})
    return {"experiment": "finetune", "scale": asdict(s), "fractions": [0.0, *fractions],
            "shares": [0.0, *shares], "target": TARGET,
            "starts": [op.label for op in ops], "fine_tuning": asdict(settings), "variant": _variant(settings),
            "robot": robot, "rows": rows,
            "wall_time_s": time.perf_counter() - start_time}


def _variant(settings: FineTuning) -> str:
    """What the figure's name adds for settings other than the default: ``-robots32-lr0.01``, or ``-own`` for
    the skills' own (``FineTuning()``)."""
    return "" if settings == FEW_ROBOTS else settings.suffix or "-own"
