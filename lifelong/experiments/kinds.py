"""Experiment ``kinds``: the paper's second hypothesis tested on compounds of every kind, and ORs.

For each compound of :mod:`lifelong.profiles.epuck_kinds` (three contradictory, three complementary, the paper's
disjoint C1-C3, and the ORs of C1-C3's pairs), tested in its own test arena on the same seeds: scratch, every
operator that composes its kind zero-shot, each constituent alone, method 1 fine-tuned with 2 % and 10 % of
scratch's steps, and a random policy. For each composition, also its action entropy on the states it visits and
its score on each constituent's own reward; for each compound, its measured kind
(:mod:`lifelong.measure.compound_kinds`) on the states the method-1 skills visit.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from lifelong.agents.config import Budget
from lifelong.arenas.robot_files import EPUCK
from lifelong.composition import operators_for
from lifelong.errors import InputError
from lifelong.experiments.keys import CompoundKey, Group, RunTag
from lifelong.experiments.runner import EVAL_SEED, Experiment, suite
from lifelong.experiments.scales import Scale, scale_named
from lifelong.experiments.stats import over_random, summary
from lifelong.library import Library
from lifelong.measure.compound_kinds import KINDS, action_entropy, kind_of, measure_kind
from lifelong.measure.diagnostics import rollout
from lifelong.profiles.epuck_kinds import COMPOUNDS, ORS, register_rewards, task_file, task_names
from lifelong.representation import FULL, TASK_SPECIFIC
from lifelong.rooms.training import FineTuneRun

TEST_STEPS = 100_000
"""Test steps per trial at most: the paper scale's 50 x 20,000 become 5 x 20,000. Table III keeps the paper's
protocol; here twelve compounds, each policy also scored on its constituents' rewards, would take two hours on
two cores, and a trial's mean over 100,000 steps already varies little (the rows' std is over trials)."""
FINE_TUNE_SHARES = (0.02, 0.10)
"""Fine-tuning budgets of the method-1 skill, as shares of scratch's steps."""
FINE_TUNED = "m1"
GROUPS = (*KINDS, "or")
"""How the table groups compounds: by the kind each was built to be, the ORs apart."""


def built_as() -> dict[str, str]:
    """Each compound of the experiment -> the kind it was built to be (``or`` for the ORs)."""
    return {c: kind for kind, names in COMPOUNDS.items() for c in names} | {o: "or" for o in ORS}


def add_kind_tasks(lib: Library) -> None:
    """Store the experiment's tasks from their task files (a task already stored with the same definition is
    kept as it is)."""
    register_rewards()
    for name in task_names():
        lib.add_task_file(Path(str(task_file(name))), exist_ok=True)


def fine_tune_budget(scale: Scale, share: float) -> Budget:
    """``share`` of scratch's steps, in whole episodes where there are enough (2 % of 20 x 5,000 is 1 x 2,000)."""
    total = share * scale.episodes * scale.steps
    episodes = max(1, int(share * scale.episodes))
    return Budget(episodes, max(1, round(total / episodes)))


def kinds(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
          gamma: float | None = None, *, learner: str | None = None, robot: str = EPUCK,
          compounds: Sequence[str] | None = None) -> dict:
    """Run the experiment (module docstring) on ``compounds`` (default all of :func:`built_as`)."""
    if not suite(robot).kinds:
        raise InputError("experiment kinds runs on the e-puck's compounds of each kind "
                         "(lifelong.profiles.epuck_kinds); "
                         f"the {robot}'s profile has none (suite.kinds)")
    chosen = scale_named(scale, gamma, learner, robot)
    chosen = replace(chosen, test_episodes=min(chosen.test_episodes, max(1, TEST_STEPS // chosen.test_steps)))
    exp, start = Experiment(lib, chosen, executor, workers), time.perf_counter()
    kinds_of = built_as()
    tasks = list(compounds) if compounds else list(kinds_of)
    unknown = [t for t in tasks if t not in kinds_of]
    if unknown:
        raise InputError(f"experiment kinds: {', '.join(unknown)} not among its compounds ({', '.join(kinds_of)})")
    add_kind_tasks(lib)
    s, trials, tuning = exp.scale, range(exp.scale.trials), exp.suite.fine_tuning
    specs = {t: lib.task(t) for t in tasks}
    prims = sorted({p for t in tasks for p in specs[t].constituent_names})
    prim = exp.primitives(prims, (FULL, TASK_SPECIFIC))
    scratch = exp.scratch(tasks)
    refused: dict[tuple[str, str], str] = {}
    ops = {t: operators_for(specs[t].kind) for t in tasks}
    composed = exp.composed_many([(t, op) for t in tasks for op in ops[t]], prim, refused)
    todo = []
    for t in tasks:
        for share in FINE_TUNE_SHARES:
            for i, base in enumerate(composed[(t, FINE_TUNED)]):
                tag = exp.tag(RunTag.fine_tuned(s.name, t, share, i, tuning.suffix))
                if lib.skill_id_by_tag(tag) is None:
                    todo.append(FineTuneRun(base, fine_tune_budget(s, share), s.seed(i), tag, tuning))
    lib.fine_tune_many(todo, executor, workers)
    rows = []
    for t in tasks:
        spec, parts = specs[t], specs[t].constituent_names
        alone = {p: [prim[RunTag.primitive(s.name, p, True, FULL, i)] for i in trials] for p in parts}
        variants = {op.label: composed[(t, op.label)] for op in ops[t] if (t, op.label) not in refused}
        for share in FINE_TUNE_SHARES:
            variants[f"{FINE_TUNED} + fine-tune {share:.0%}"] = [
                lib.skill_id_by_tag(exp.tag(RunTag.fine_tuned(s.name, t, share, i, tuning.suffix))) for i in trials]
        groups: dict[CompoundKey, Group] = {
            CompoundKey(t, "scratch", "scratch"): Group(t, [scratch[RunTag.scratch(s.name, t, i)] for i in trials]),
            CompoundKey(t, "random", "random"): Group(t, [None] * s.trials),
            **{CompoundKey(t, "alone", p): Group(t, skills) for p, skills in alone.items()},
            **{CompoundKey(t, "variant", label): Group(t, skills) for label, skills in variants.items()},
            # on each constituent's own reward: the constituent itself, random, and every composition
            **{CompoundKey(p, "alone", p): Group(p, skills) for p, skills in alone.items()},
            **{CompoundKey(p, "random", "random"): Group(p, [None] * s.trials) for p in parts},
            **{CompoundKey(p, "variant", f"{t} {label}"): Group(p, skills) for label, skills in variants.items()
               for p in parts},
        }
        tested = {key: summary(rewards) for key, rewards in exp.test(groups, spec.resolve_arena(None)).items()}
        rows.append(_row(lib, exp, spec, tested, alone, variants, refused, kinds_of[t]))
        rows[-1]["skills"]["scratch"] = groups[CompoundKey(t, "scratch", "scratch")].skills
    ands = [r for r in rows if r["kind"] == "and"]
    return {"experiment": "kinds", "scale": asdict(s), "robot": robot, "rows": rows,
            "by_kind": _by_kind(rows, lambda r: r["built_as"]),
            "by_measured_kind": _by_kind(ands, lambda r: r["measured"]["kind"]),
            "wall_time_s": time.perf_counter() - start}


def _row(lib, exp, spec, tested, alone, variants, refused, built) -> dict:
    t, parts = spec.name, spec.constituent_names
    scr, rand = tested[CompoundKey(t, "scratch", "scratch")], tested[CompoundKey(t, "random", "random")]

    def normalized(value: float) -> float | None:
        return over_random(value, scr["mean"], rand["mean"])

    def on_own(p: str, value: float) -> float | None:
        """A policy's score on constituent ``p``'s reward, normalized by ``p``'s skill alone and random."""
        return over_random(value, tested[CompoundKey(p, "alone", p)]["mean"],
                           tested[CompoundKey(p, "random", "random")]["mean"])

    measured, entropy = _kind_and_entropy(lib, exp, spec, alone, variants)
    out_alone = {p: tested[CompoundKey(t, "alone", p)] | {"normalized": normalized(
        tested[CompoundKey(t, "alone", p)]["mean"])} for p in parts}
    out_variants = {}
    for label in variants:
        v = tested[CompoundKey(t, "variant", label)]
        out_variants[label] = v | {
            "normalized": normalized(v["mean"]), "entropy": entropy.get(label),
            "own": {p: on_own(p, tested[CompoundKey(p, "variant", f"{t} {label}")]["mean"]) for p in parts}}
    best = max(out_alone, key=lambda p: out_alone[p]["mean"])
    zero_shot = {label: v["normalized"] for label, v in out_variants.items() if "fine-tune" not in label}
    best_op = max(zero_shot, key=lambda k: -np.inf if zero_shot[k] is None else zero_shot[k])
    return {"task": t, "kind": spec.kind, "built_as": built, "constituents": list(parts), "arena":
            spec.test_arena["name"], "measured": measured, "scratch": scr, "random": rand, "alone": out_alone,
            "best_constituent": {"task": best, "normalized": out_alone[best]["normalized"]},
            "variants": out_variants, "best_operator": {"label": best_op, "normalized": zero_shot[best_op]},
            "refused": {label: reason for (task, label), reason in refused.items() if task == t},
            "seeds": [EVAL_SEED + exp.scale.seed(i) for i in range(exp.scale.trials)],
            "skills": {**{f"{p} alone": k for p, k in alone.items()}, **variants}}


KIND_STEPS = 2_000
"""Steps of each of the two robots whose visits the kind is measured on, per trial (diagnose's default)."""


def _kind_and_entropy(lib, exp, spec, alone, variants) -> tuple[dict, dict[str, float | None]]:
    """The compound's kind on the states each trial's method-1 skill visits (two robots from the test seeds,
    :data:`KIND_STEPS` steps each), averaged over trials; and each variant's mean action entropy there."""
    s, per_trial, entropy = exp.scale, [], {label: [] for label in variants}
    arena, steps = spec.resolve_arena(None), min(exp.scale.test_steps, KIND_STEPS)
    for i in range(s.trials):
        states, features, *_ = rollout(spec, lib.policy(variants[FINE_TUNED][i]), arena, 2, steps, EVAL_SEED)
        constituents = {p: lib.policy(skills[i]) for p, skills in alone.items()}
        per_trial.append(measure_kind(constituents, states, features))
        for label, skills in variants.items():
            entropy[label].append(action_entropy(lib.policy(skills[i]), states, features))
    shares = {k: float(np.mean([getattr(m, k) for m in per_trial])) for k in ("agree", "opposed", "indifferent",
                                                                              "other")}
    measured = {"kind": kind_of(shares["agree"], shares["opposed"], shares["indifferent"] + shares["other"]),
                **shares, "per_trial": [m.kind for m in per_trial]}
    return measured, {k: None if None in v else float(np.mean(v)) for k, v in entropy.items()}


def _by_kind(rows: list[dict], group_of) -> dict:
    """Per group of compounds (``group_of(row)``: the kind each was built to be, the ORs apart; or the ANDs'
    measured kind): the mean normalized score of each variant and of the best constituent, method 1's entropy
    and own-reward scores."""
    out = {}
    for group in GROUPS:
        mine = [r for r in rows if group_of(r) == group]
        if not mine:
            continue
        labels = sorted({label for r in mine for label in r["variants"]})
        mean = {label: _mean([r["variants"][label]["normalized"] for r in mine if label in r["variants"]])
                for label in labels}
        m1 = [r["variants"][FINE_TUNED] for r in mine if FINE_TUNED in r["variants"]]
        best_alone = _mean([r["best_constituent"]["normalized"] for r in mine])
        out[group] = {"compounds": [r["task"] for r in mine], "measured": [r["measured"]["kind"] for r in mine],
                      "normalized": mean, "best_constituent": best_alone,
                      "best_operator": _mean([r["best_operator"]["normalized"] for r in mine]),
                      "m1_minus_best_constituent": None if mean.get(FINE_TUNED) is None or best_alone is None
                      else mean[FINE_TUNED] - best_alone,
                      "m1_entropy": _mean([v["entropy"] for v in m1]),
                      "m1_own": _mean([x for v in m1 for x in v["own"].values()])}
    return out


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None
