"""The composition limit: how many skills can be averaged before the result stops working?

A limit file (TOML) names the primitives and one arena that holds everything they need. For each size n it
takes every AND of n of them, or a seeded sample of ``sample`` where there are more. An AND the library already
knows (the paper's C1-C4) is that task, in its own arena; every other one is a new task that trains and is
tested in the file's arena. Each compound's constituents are checked against its arena: a primitive whose
sensors would never fire there (ground sensors without black floor, the camera without a blue robot, a
registered sensor whose ``present`` says no) is refused before anything is stored.

Per compound and trial: a skill learned from scratch (the reference), each operator's zero-shot composition of
the seed's primitives, each constituent alone, and ``solve``'s fine-tuning of the best zero-shot start in
increments until it reaches ``target`` of scratch on solve's check (the steps it took). Everything is tested
in the compound's test arena, normalized (x − random) / (scratch − random).
"""

from __future__ import annotations

import itertools
import random
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from lifelong.arenas import ArenaError, ArenaSpec, load_arena
from lifelong.composition import OPERATORS, operator
from lifelong.errors import InputError
from lifelong.experiments.draws import arena_lacks
from lifelong.experiments.files import experiment_file
from lifelong.experiments.keys import Group, RunTag
from lifelong.experiments.runner import Experiment, suite
from lifelong.experiments.scales import scale_named
from lifelong.experiments.stats import over_random, summary
from lifelong.experiments.stream import plan_robot, settings, solve_prefix
from lifelong.library import Library
from lifelong.representation import FULL
from lifelong.rooms.solve import SolveRequest, reward_at
from lifelong.tasks import TaskSpec, conjunction, every_builtin_task, read_toml, task_from_file

TEST_EPISODES = {"paper": 10}
"""The limit's test phase at the paper scale: 10 x 20,000 steps per trial instead of Table III's 50 (about 70
tested policies per size, 10 trials each); the quick scale keeps its own."""


class LimitFile(BaseModel):
    """A limit experiment as written."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    name: str | None = None
    """The experiment's name (default: the file's)."""
    description: str = ""
    """One line for people."""
    primitives: list[str] = Field(min_length=2)
    """Names (the paper's or stored) or task files (``*.toml``, relative to this file)."""
    arena: str
    """Where every new compound trains and is tested: an arena file (relative to this file) or a name."""
    sizes: list[int] | None = None
    """The n to build (default 2 .. the number of primitives)."""
    sample: int = Field(3, ge=1)
    """Compounds per size at most; every subset where there are no more."""
    seed: int = 0
    """Seed of the draw of the sample."""
    operators: list[str] = ["1", "2", "arbitration", "and-min"]
    """The composition operators measured zero-shot (`lifelong compose --help` lists them)."""
    target: float = Field(0.95, gt=0, le=2)
    """Fine-tuning stops at this share of scratch's normalized score."""
    and_reward: Literal["mean", "min"] = "mean"
    """The ANDs' reward: the constituents' mean (the paper's) or their min (no partial credit)."""


@dataclass(frozen=True)
class Compound:
    task: TaskSpec
    size: int
    new: bool
    """A task this experiment defines (False: one the library knew, e.g. C1)."""


@dataclass(frozen=True)
class LimitPlan:
    name: str
    """The experiment's name (default: the file's)."""
    primitives: tuple[TaskSpec, ...]
    compounds: tuple[Compound, ...]
    operators: tuple[str, ...]
    """The composition operators measured zero-shot (`lifelong compose --help` lists them)."""
    target: float
    """Fine-tuning stops at this share of scratch's normalized score."""


def read_limit(path: str | Path | None, lib: Library) -> LimitPlan:
    """Read and check a limit file, storing nothing."""
    path = experiment_file("limit", path)
    data = read_toml(path, LimitFile, "limit file")

    def known(name: str) -> TaskSpec:
        try:
            return lib.task(name)
        except InputError:
            raise InputError(f"{path}: unknown task {name!r}; name the paper's primitives, the library's, or a "
                             "task file (*.toml)") from None

    prims = [task_from_file(path.parent / p, known) if p.endswith(".toml") else known(p) for p in data.primitives]
    names = [p.name for p in prims]
    for p in prims:
        if p.kind != "primitive":
            raise InputError(f"{path}: {p.name} is an {p.connective}; a limit file lists primitives")
    if len(set(names)) != len(names):
        raise InputError(f"{path}: a primitive is listed twice ({', '.join(names)})")
    for name in data.operators:
        if name not in OPERATORS:
            raise InputError(f"{path}: unknown operator {name!r}; choose among {', '.join(OPERATORS)}")
        if "and" not in OPERATORS[name].compounds:
            raise InputError(f"{path}: operator {name}: the limit experiment composes ANDs, and "
                             f"{OPERATORS[name].refusal}")
    sizes = data.sizes or list(range(2, len(prims) + 1))
    bad = [n for n in sizes if not 2 <= n <= len(prims)]
    if bad:
        raise InputError(f"{path}: sizes {bad} are not between 2 and the {len(prims)} primitives listed")
    local = path.parent / data.arena
    try:
        arena = load_arena(local if data.arena.endswith(".toml") else data.arena)
    except ArenaError as exc:
        raise InputError(f"{path}: arena: {exc}") from None
    stored = {frozenset(t.constituent_names): t for t in (*every_builtin_task().values(), *lib.tasks())
              if t.kind == "and" and t.and_reward == data.and_reward}
    draw = random.Random(data.seed)
    compounds = []
    for n in sorted(set(sizes)):
        subsets = list(itertools.combinations(prims, n))
        if len(subsets) > data.sample:
            subsets = [subsets[i] for i in sorted(draw.sample(range(len(subsets)), data.sample))]
        for parts in subsets:
            names_n = frozenset(p.name for p in parts)
            if names_n in stored and _same_constituents(stored[names_n], parts):
                task, new = stored[names_n], False
            else:
                prefix = "and-min-" if data.and_reward == "min" else "and-"
                task = conjunction(prefix + "-".join(p.name for p in parts), parts, arena, test_arena=arena,
                                   and_reward=data.and_reward)
                new = True
            where = task.resolve_arena(None)
            lacks = [f"{what} for {p.name}" for p in parts for what in arena_lacks(where, p.features)]
            if lacks:
                raise InputError(f"{path}: {task.name} is tested in {where.name}, which lacks "
                                 f"{'; '.join(lacks)}; add what is missing to the arena")
            compounds.append(Compound(task, n, new))
    return LimitPlan(data.name or path.stem, tuple(prims), tuple(compounds), tuple(data.operators), data.target)


def _same_constituents(task: TaskSpec, parts: tuple[TaskSpec, ...]) -> bool:
    by_name = {c.name: c for c in task.constituents}
    return all(by_name.get(p.name) == p for p in parts)


def limit(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
          gamma: float | None = None, *, learner: str | None = None, path: str | Path | None = None,
          robot: str | None = None, increment: int | None = None) -> dict:
    """The experiment of the module docstring, on the limit file at ``path`` (default: ``robot``'s built-in
    limit file, p1-p3 on the e-puck), fine-tuning in increments of ``increment`` steps (default: one training
    episode of the scale)."""
    started = time.perf_counter()
    if path is None and robot is not None:
        path = suite(robot).limit
    plan = read_limit(path, lib)  # a bad file stops here, with nothing stored
    robot = plan_robot(plan.primitives, robot, experiment_file("limit", path))
    base = scale_named(scale, gamma, learner, robot)
    check, limits = settings(base, increment)  # a bad increment stops here too
    exp = Experiment(lib, replace(base, test_episodes=TEST_EPISODES.get(base.name, base.test_episodes)), executor,
                     workers)
    s, trials = exp.scale, range(exp.scale.trials)
    for p in plan.primitives:
        if p.name not in every_builtin_task():
            lib.add_task(p, exist_ok=True)
    for c in plan.compounds:
        if c.new:
            lib.add_task(c.task, exist_ok=True)
    ops = [operator(name) for name in plan.operators]
    reps = sorted({op.representation for op in ops} | {FULL})
    prim = exp.primitives([p.name for p in plan.primitives], reps)
    scratch = exp.scratch([c.task.name for c in plan.compounds])
    limits = replace(limits, fine_tune_cap=limits.cap, give_up_early=False)  # fine-tune only: no scratch
    solver = lib.solver(check, limits, executor, workers)
    prefix = solve_prefix(s, f"limit-{plan.name}", limits)
    refused: dict[tuple[str, str], str] = {}  # an operator that does not apply to a compound is a finding, not a stop
    composed = exp.composed_many([(c.task.name, op) for c in plan.compounds for op in ops], prim, refused)
    requests = []
    for c in plan.compounds:
        refs = [scratch[RunTag.scratch(s.name, c.task.name, i)] for i in trials]
        goal = reward_at(plan.target, float(np.mean(solver.rewards(c.task, refs))),
                             solver.rewards(c.task, [None])[0])
        for i in trials:
            known = {p: prim[RunTag.primitive(s.name, p, True, FULL, i)] for p in c.task.constituent_names}
            requests.append(SolveRequest(c.task.name, goal, i, known, tag=f"{prefix}/{c.task.name}/solve/t{i}"))
    solved = solver.solve(requests)
    groups: dict[tuple[str, str], Group] = {}
    for k, c in enumerate(plan.compounds):
        name = c.task.name
        groups[(name, "scratch")] = Group(name, [scratch[RunTag.scratch(s.name, name, i)] for i in trials])
        groups[(name, "random")] = Group(name, [None] * s.trials)
        for op in ops:
            if (name, op.label) in composed:
                groups[(name, op.label)] = Group(name, composed[(name, op.label)])
        for p in c.task.constituent_names:
            groups[(name, f"{p} alone")] = Group(name, [prim[RunTag.primitive(s.name, p, True, FULL, i)]
                                                        for i in trials])
        groups[(name, "fine-tuned")] = Group(name, [x.skill for x in solved[k * s.trials:(k + 1) * s.trials]])
    arenas: dict[str, tuple[ArenaSpec, list]] = {}
    for key in groups:
        arena = lib.task(key[0]).resolve_arena(None)
        arenas.setdefault(arena.name, (arena, []))[1].append(key)
    tested = {}
    for arena, keys in arenas.values():
        tested |= {key: summary(v) for key, v in exp.test({key: groups[key] for key in keys}, arena).items()}
    rows = []
    for k, c in enumerate(plan.compounds):
        name = c.task.name
        scr, rand = tested[(name, "scratch")]["mean"], tested[(name, "random")]["mean"]

        def norm(label: str, name=name, scr=scr, rand=rand) -> float | None:
            found = tested.get((name, label))
            return None if found is None else over_random(found["mean"], scr, rand)

        alone = {p: norm(f"{p} alone") for p in c.task.constituent_names}
        best_p = max(alone, key=lambda p: alone[p] if alone[p] is not None else -np.inf)
        mine = solved[k * s.trials:(k + 1) * s.trials]
        full = float(np.mean([lib.store.trained_steps(x) for x in groups[(name, "scratch")].skills]))
        rows.append({"task": name, "size": c.size, "new": c.new, "constituents": list(c.task.constituent_names),
                     "arena": c.task.resolve_arena(None).name, "scratch": tested[(name, "scratch")],
                     "random": tested[(name, "random")],
                     "zero_shot": {op.label: norm(op.label) for op in ops},
                     "refused": {op.label: refused[(name, op.label)] for op in ops if (name, op.label) in refused},
                     "alone": alone, "best_constituent": {"task": best_p, "normalized": alone[best_p]},
                     "fine_tune": {"steps": float(np.mean([x.steps for x in mine])),
                                   "fraction": float(np.mean([x.steps for x in mine])) / full,  # as trained
                                   "met": sum(x.met for x in mine), "normalized": norm("fine-tuned")}})
    return {"experiment": "limit", "robot": robot, "limit": plan.name, "path": str(path), "scale": asdict(s),
            "operators": [op.label for op in ops], "target": plan.target,
            "limits": {"increment": limits.increment, "cap": limits.cap}, "rows": rows, "by_size": by_size(rows),
            "wall_time_s": time.perf_counter() - started}


def by_size(rows: list[dict]) -> list[dict]:
    """Per n: each operator's (and the best constituent's, and fine-tuning's) mean, min and max normalized
    score over the compounds of that size."""
    out = []
    for n in sorted({r["size"] for r in rows}):
        mine = [r for r in rows if r["size"] == n]
        lines = {label: [r["zero_shot"][label] for r in mine] for label in mine[0]["zero_shot"]}
        lines["best constituent"] = [r["best_constituent"]["normalized"] for r in mine]
        lines["fine-tuned"] = [r["fine_tune"]["normalized"] for r in mine]
        stats = {label: _band([v for v in values if v is not None]) for label, values in lines.items()}
        out.append({"size": n, "compounds": len(mine), "lines": stats,
                    "fine_tune_fraction": float(np.mean([r["fine_tune"]["fraction"] for r in mine]))})
    return out


def _band(values: list[float]) -> dict:
    if not values:
        return {"mean": None, "min": None, "max": None}
    return {"mean": float(np.mean(values)), "min": float(min(values)), "max": float(max(values))}


__all__ = ["Compound", "LimitFile", "LimitPlan", "arena_lacks", "by_size", "limit", "read_limit"]
