"""The lifelong stream: tasks arrive one after another; what does a growing library save?

A stream file (TOML) lists the tasks in the order they arrive. Each trial runs the stream twice on the same
seeds: once *with the library* (``solve``: reuse, compose, fine-tune in increments, scratch as a last resort,
seeing only the skills this trial's stream made so far), and once *from scratch* (``solve`` with nothing to
reuse: learning from scratch in the same increments, stopping at the same target). The target of every task is
``target`` (default 0.95) of the way from the random policy to a skill learned from scratch with the scale's
full budget (Table II/III's runs, same tags), on solve's check.

Reported per task and cumulatively: the training steps of each arm and of the full budget, the final test
reward of each (the scale's test phase, normalized (x − random) / (scratch − random)), and forward transfer as
Continual World defines it: (AUC − AUC_scratch) / (1 − AUC_scratch), the areas under the normalized check
curves (clipped to [0, 1], best skill so far, held after solve stops) over the task's cap.
"""

from __future__ import annotations

import itertools
import random
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from lifelong.arenas import ArenaError, load_arena
from lifelong.errors import InputError
from lifelong.experiments.doable import check_doable
from lifelong.experiments.draws import arena_lacks
from lifelong.experiments.files import experiment_file
from lifelong.experiments.keys import Group, RunTag
from lifelong.experiments.runner import Experiment, suite
from lifelong.experiments.scales import Scale, scale_named
from lifelong.experiments.stats import bootstrap_interval, bootstrap_ratio, over_random, summary
from lifelong.library import Library
from lifelong.representation import FULL
from lifelong.rooms.solve import Check, Limits, Solution, SolveRequest, Strategy, reward_at
from lifelong.tasks import TaskSpec, conjunction, every_builtin_task, read_toml, task_from_file

CHECKS = {"quick": Check(trials=3, episodes=2, steps=1_000), "paper": Check(trials=5, episodes=2, steps=2_000)}
"""Solve's check at each scale (scales with another gamma use their base scale's)."""


class StreamDraw(BaseModel):
    """A stream drawn rather than listed: its primitives first, then ``compounds`` ANDs of ``sizes[0]`` to
    ``sizes[1]`` of them, every set at most once, in the order ``seed`` draws them."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    primitives: list[str] = Field(min_length=2)
    """Names or task files (``*.toml``, relative to the stream file) of primitives."""
    compounds: int = Field(ge=1)
    """How many compounds to draw (at most as many sets of ``sizes`` as the primitives make)."""
    sizes: tuple[int, int] = (2, 4)
    """The fewest and the most primitives a compound has."""
    and_reward: Literal["mean", "min"] = "mean"
    """The ANDs' reward: the constituents' mean (the paper's) or their min (no partial credit)."""
    seed: int = Field(0, ge=0)
    """The draw's seed: the same seed, the same stream."""
    arena: str | None = None
    """Where a new compound is trained and tested (a built-in name or ``*.toml``); default: the robot's test
    arena. A compound the library already has keeps its own."""


class StreamFile(BaseModel):
    """A stream as written: ``tasks`` are names (the paper's, or stored) or task files (``*.toml``, relative
    to the stream file), in the order they arrive; or ``[draw]`` draws them."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    name: str | None = None
    """The stream's name (default: the file's)."""
    description: str = ""
    """One line for people."""
    target: float = Field(0.95, gt=0, le=2)
    """Each task counts as done at this share of its scratch skill's normalized score."""
    tasks: list[str] | None = Field(None, min_length=1)
    """The tasks in arrival order: names (built-in or stored) or task files (`*.toml`, relative to this file)."""
    draw: StreamDraw | None = None
    """Draw the tasks instead (``[draw]``): the built-in long streams (``paper-long``, ``paper-long-min``,
    ``burger-long``, ``burger-long-min``) are drawn so."""

    @model_validator(mode="after")
    def _listed_or_drawn(self) -> StreamFile:
        if (self.tasks is None) == (self.draw is None):
            raise ValueError("a stream lists its tasks (tasks = [...]) or draws them ([draw]): one of the two")
        return self


@dataclass(frozen=True)
class Stream:
    name: str
    """The stream's name (default: the file's)."""
    target: float
    """Each task counts as done at this share of its scratch skill's normalized score."""
    tasks: tuple[TaskSpec, ...]
    """In arrival order; a task may come again (the library then reuses what it made)."""


def read_stream(path: str | Path | None, lib: Library) -> Stream:
    """Read and check a stream file without storing anything: every task must be known, and every compound's
    constituents must arrive before it."""
    path = experiment_file("stream", path)
    data = read_toml(path, StreamFile, "stream file")
    seen: dict[str, TaskSpec] = {}
    order: list[TaskSpec] = []

    def lookup(name: str) -> TaskSpec:
        if name in seen:
            return seen[name]
        try:
            return lib.task(name)
        except InputError:
            raise InputError(f"{path}: unknown task {name!r}; the stream knows the built-in tasks "
                             f"({', '.join(every_builtin_task())}), the library's and task files (*.toml)") from None

    def entry_spec(entry: str) -> TaskSpec:
        return task_from_file(path.parent / entry, lookup) if entry.endswith(".toml") else lookup(entry)

    # listed: read one by one, so that a task file may build on the ones before it (a generator, not a list)
    entries = (entry_spec(e) for e in data.tasks) if data.draw is None else _drawn(path, data.draw, lib, entry_spec)
    for position, spec in enumerate(entries):
        late = [c for c in spec.constituent_names if c not in seen]
        if late:
            raise InputError(f"{path}: tasks[{position}] {spec.name} arrives before its constituent "
                             f"{', '.join(late)}; list {' and '.join(late)} earlier in the stream")
        if spec.name in seen and seen[spec.name] != spec:
            raise InputError(f"{path}: tasks[{position}] defines {spec.name} again, differently")
        seen[spec.name] = spec
        order.append(spec)
    return Stream(data.name or path.stem, data.target, tuple(order))


def _drawn(path: Path, draw: StreamDraw, lib: Library, entry_spec) -> list[TaskSpec]:
    """The primitives, then the compounds ``draw`` asks for: each set of primitives at most once, a set the
    library already has an AND of (of the same reward) as that task, every other a new AND tested in the
    draw's arena, which must hold what each constituent's features read."""
    prims = []
    for i, entry in enumerate(draw.primitives):
        try:
            prims.append(entry_spec(entry))
        except InputError as exc:  # the message names the file: it now names the key too
            raise InputError(str(exc).replace(f"{path}: ", f"{path}: draw.primitives[{i}]: ", 1)) from None
    for i, p in enumerate(prims):
        if p.kind != "primitive":
            raise InputError(f"{path}: draw.primitives[{i}] {p.name} is an {p.kind.upper()}; a draw lists primitives")
    if len({p.name for p in prims}) != len(prims):
        raise InputError(f"{path}: draw.primitives lists a primitive twice")
    low, high = draw.sizes
    if not 2 <= low <= high <= len(prims):
        raise InputError(f"{path}: draw.sizes {list(draw.sizes)}: a compound has from 2 to the {len(prims)} "
                         "primitives listed, the smaller size first")
    sets = [c for n in range(low, high + 1) for c in itertools.combinations(prims, n)]
    if draw.compounds > len(sets):
        raise InputError(f"{path}: draw.compounds asks for {draw.compounds}, and {len(prims)} primitives make "
                         f"{len(sets)} compounds of {low} to {high}; ask for at most {len(sets)}")
    robot = plan_robot(prims, None, path)
    try:
        local = path.parent / draw.arena if draw.arena else None
        arena = load_arena(local if draw.arena and draw.arena.endswith(".toml") else draw.arena
                           or suite(robot).test_arena)
    except ArenaError as exc:
        raise InputError(f"{path}: draw.arena: {exc}") from None
    stored = {frozenset(t.constituent_names): t for t in (*every_builtin_task().values(), *lib.tasks())
              if t.kind == "and" and t.and_reward == draw.and_reward}
    out = list(prims)
    for parts in random.Random(draw.seed).sample(sets, draw.compounds):
        names = [p.name for p in parts]
        task = stored.get(frozenset(names))
        if task is None:
            prefix = "and-min-" if draw.and_reward == "min" else "and-"
            task = conjunction(prefix + "-".join(names), parts, arena, test_arena=arena, and_reward=draw.and_reward)
        where = task.resolve_arena(None)
        lacks = [f"{what} for {p.name}" for p in parts for what in arena_lacks(where, p.features)]
        if lacks:
            raise InputError(f"{path}: {task.name} is tested in {where.name}, which lacks {'; '.join(lacks)}; "
                             "give draw.arena one that holds them")
        out.append(task)
    return out


def settings(scale: Scale, increment: int | None = None) -> tuple[Check, Limits]:
    """Solve's check and limits at ``scale``: increments of one training episode (or ``increment`` steps),
    capped at the full budget, fine-tuning as the robot's experiments do."""
    base = scale.name.split("-")[0]
    check = CHECKS.get(base, CHECKS["quick"])
    cap = scale.episodes * scale.steps
    if increment is not None and not 0 < increment <= cap:
        raise InputError(f"--increment must be between 1 and the scale's budget ({cap:,} steps), got {increment:,}")
    check = replace(check, deterministic=scale.deterministic)
    return check, Limits(increment=increment or scale.steps, cap=cap, config=scale.config,
                         tuning=suite(scale.robot).fine_tuning)


def solve_prefix(scale: Scale, kind: str, limits: Limits) -> str:
    """Where an experiment's solve runs are stored (``paper/stream-burger``); another increment than the
    scale's episode, or checks whose Gaussian skills draw, make other runs, stored apart
    (``paper/stream-burger-every5000``, ``paper/stream-burger-drawn``)."""
    every = "" if limits.increment == scale.steps else f"-every{limits.increment}"
    drawn = "" if scale.deterministic else "-drawn"
    return f"{scale.name}/{kind}{every}{drawn}"


def plan_robot(tasks: Sequence[TaskSpec], robot: str | None, where: Path) -> str:
    """The one robot a stream's or limit's tasks are for; ``robot`` (``--robot``), when given, must be it."""
    robots = sorted({t.robot for t in tasks})
    if len(robots) > 1:
        raise InputError(f"{where}: its tasks are for different robots ({', '.join(robots)}); an experiment runs "
                         "on one")
    if robot is not None and robots[0] != robot:
        raise InputError(f"{where}: its tasks are for the {robots[0]}, not the {robot} that --robot names")
    return robots[0]


def stream(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
           gamma: float | None = None, *, learner: str | None = None, path: str | Path | None = None,
           robot: str | None = None, increment: int | None = None) -> dict:
    """The experiment of the module docstring, on the stream file at ``path`` (default: ``robot``'s built-in
    stream, the paper's on the e-puck), solving in increments of ``increment`` steps (default: one training
    episode of the scale)."""
    started = time.perf_counter()
    if path is None and robot is not None:
        path = suite(robot).stream
    plan = read_stream(path, lib)  # a bad stream stops here, with nothing stored
    robot = plan_robot(plan.tasks, robot, experiment_file("stream", path))
    s = scale_named(scale, gamma, learner, robot)
    check, limits = settings(s, increment)  # a bad increment stops here too
    exp, trials = Experiment(lib, s, executor, workers), range(s.trials)
    for spec in plan.tasks:  # every check passed: only now is anything stored
        if spec.name not in every_builtin_task():
            lib.add_task(spec, exist_ok=True)
    names = list(dict.fromkeys(t.name for t in plan.tasks))
    specs = {t.name: t for t in plan.tasks}
    reference = exp.train([exp.run(_reference_tag(s, specs[n], i), FULL) for n in names for i in trials])
    ref = {n: [reference[_reference_tag(s, specs[n], i)] for i in trials] for n in names}
    solver = lib.solver(check, limits, executor, workers)
    baseline = {n: (float(np.mean(solver.rewards(specs[n], ref[n]))), solver.rewards(specs[n], [None])[0])
                for n in names}
    goal = {n: reward_at(plan.target, *baseline[n]) for n in names}
    doable = {n: check_doable(specs[n], [specs[c] for c in specs[n].constituent_names], ref[n],
                              {c: ref[c] for c in specs[n].constituent_names}, lib.store.policy, check.seeds,
                              check.episodes, check.steps, check.deterministic)
              for n in names if specs[n].kind == "and"}
    prefix = solve_prefix(s, f"stream-{plan.name}", limits)

    def request(k: int, spec: TaskSpec, i: int, arm: Strategy, known: dict[str, int]) -> SolveRequest:
        return SolveRequest(spec.name, goal[spec.name], i, known, arm, f"{prefix}/{arm}/t{i}/{k}-{spec.name}")

    scratch_arm = solver.solve([request(k, t, i, "scratch", {}) for k, t in enumerate(plan.tasks) for i in trials])
    known: list[dict[str, int]] = [{} for _ in trials]
    library_arm: list[list[Solution]] = []
    for k, spec in enumerate(plan.tasks):
        solved = solver.solve([request(k, spec, i, "library", known[i]) for i in trials])
        for i, solution in enumerate(solved):
            known[i][spec.name] = solution.skill
        library_arm.append(solved)
    by_position = [scratch_arm[k * s.trials:(k + 1) * s.trials] for k in range(len(plan.tasks))]
    tested = _test(exp, plan, ref, library_arm, by_position)
    rows = []
    for k, spec in enumerate(plan.tasks):
        t = tested[k]
        ref_mean, rand_mean = t["reference"]["mean"], t["random"]["mean"]
        norm = {arm: over_random(t[arm]["mean"], ref_mean, rand_mean) for arm in ("library", "scratch")}
        curves = {arm: [_curve(sol, *baseline[spec.name], limits.cap) for sol in sols]
                  for arm, sols in (("library", library_arm[k]), ("scratch", by_position[k]))}
        auc = {arm: float(np.mean([c.mean() for c in cs])) for arm, cs in curves.items()}
        transfer = (auc["library"] - auc["scratch"]) / (1 - auc["scratch"]) if auc["scratch"] < 1 else None
        rows.append({
            "position": k, "task": spec.name, "kind": spec.kind, "constituents": list(spec.constituent_names),
            "target": goal[spec.name], "check_reference": baseline[spec.name][0],
            "check_random": baseline[spec.name][1],
            "steps": {"library": _mean_steps(library_arm[k]), "scratch": _mean_steps(by_position[k]),
                      "full": float(np.mean([lib.store.trained_steps(r) for r in ref[spec.name]]))},
            "steps_per_trial": {"library": [x.steps for x in library_arm[k]],
                                "scratch": [x.steps for x in by_position[k]]},
            "abandoned": _mean_steps(library_arm[k], _abandoned),
            "zero_shot": _zero_shot(library_arm[k]),
            "doable": doable[spec.name].to_dict() if spec.name in doable else None,
            "met": {"library": sum(x.met for x in library_arm[k]), "scratch": sum(x.met for x in by_position[k])},
            "how": _how(library_arm[k]),
            "test": {arm: t[arm] for arm in ("library", "scratch", "reference", "random")},
            "normalized": norm,
            "auc": auc,
            "auc_per_trial": {arm: [float(c.mean()) for c in cs] for arm, cs in curves.items()},
            "forward_transfer": transfer,
        })
    totals = {arm: float(sum(r["steps"][arm] for r in rows)) for arm in ("library", "scratch", "full")}
    cumulative = {arm: np.cumsum([r["steps"][arm] for r in rows]).tolist() for arm in totals}
    fts = [r["forward_transfer"] for r in rows if r["forward_transfer"] is not None]
    worst = min((r["normalized"]["library"] for r in rows if r["normalized"]["library"] is not None), default=None)
    degenerate = [{"task": r["task"], "why": r["doable"]["why"]} for r in rows if r["doable"] and not r["doable"]["ok"]]
    kept = [r for r in rows if not (r["doable"] and not r["doable"]["ok"])]
    kept_totals = {arm: sum(r["steps"][arm] for r in kept) for arm in ("library", "scratch")}
    return {"experiment": "stream", "stream": plan.name, "robot": robot, "path": str(path), "scale": asdict(s),
            "target": plan.target, "check": asdict(check), "limits": {"increment": limits.increment,
                                                                      "cap": limits.cap,
                                                                      "fine_tune_cap": limits.fine_tuning},
            "rows": rows, "totals": totals, "cumulative": cumulative,
            "ratio_scratch_to_library": totals["scratch"] / totals["library"] if totals["library"] else None,
            "ratio_full_to_library": totals["full"] / totals["library"] if totals["library"] else None,
            "forward_transfer": float(np.mean(fts)) if fts else None,
            "intervals": {"saving": bootstrap_ratio(*_trial_totals(rows)),
                          "forward_transfer": _transfer_interval(rows)},
            "amortization": _amortization(rows),
            "zero_shot": _zero_shot_summary(rows),
            "abandoned": float(sum(r["abandoned"] for r in rows)),
            "degenerate": degenerate,
            "ratio_doable": (kept_totals["scratch"] / kept_totals["library"] if degenerate and kept_totals["library"]
                             else None),
            "worst_normalized_library": worst, "wall_time_s": time.perf_counter() - started}


def _reference_tag(s: Scale, spec: TaskSpec, trial: int) -> RunTag:
    """Table II/III's tag of the full-budget run from scratch (a primitive in its scaffold, representation #1)."""
    if spec.compound:
        return RunTag.scratch(s.name, spec.name, trial)
    return RunTag.primitive(s.name, spec.name, True, FULL, trial)


def _mean_steps(solutions: list[Solution], steps=lambda x: x.steps) -> float:
    return float(np.mean([steps(x) for x in solutions]))


def _abandoned(solution: Solution) -> int:
    """Steps spent fine-tuning a start that solve then left for learning from scratch: what it paid twice."""
    if not any(h.action == "scratch" for h in solution.history):
        return 0
    return sum(h.steps for h in solution.history if h.action == "fine-tune")


def _zero_shot(solutions: list[Solution]) -> dict | None:
    """Of a compound's trials, how many tried a zero-shot start (composed by which operator) and how many met
    the target with it or with a constituent alone, before any training; None where no trial composed."""
    tried = [x for x in solutions if any(h.action == "compose" for h in x.history)]
    if not tried:
        return None
    operators: dict[str, dict[str, int]] = {}
    alone = met = 0
    for x in tried:
        composed = next(h for h in x.history if h.action == "compose")
        hit = operators.setdefault(composed.method or "1", {"tried": 0, "met": 0})
        hit["tried"] += 1
        hit["met"] += composed.reward >= x.target
        alone_hit = any(h.action == "alone" and h.reward >= x.target for h in x.history)
        alone += alone_hit
        met += composed.reward >= x.target or alone_hit
    return {"tried": len(tried), "met": met, "alone_met": alone, "by_operator": operators}


def _zero_shot_summary(rows: list[dict]) -> dict:
    """The zero-shot hit rate over the stream's compounds' trials: any start, a constituent alone, per operator."""
    found = [r["zero_shot"] for r in rows if r["zero_shot"]]
    out = {"tried": sum(z["tried"] for z in found), "met": sum(z["met"] for z in found),
           "alone_met": sum(z["alone_met"] for z in found), "by_operator": {}}
    for z in found:
        for op, hit in z["by_operator"].items():
            mine = out["by_operator"].setdefault(op, {"tried": 0, "met": 0})
            mine["tried"] += hit["tried"]
            mine["met"] += hit["met"]
    return out


def _trial_totals(rows: list[dict], upto: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each trial's steps over the first ``upto`` tasks (all by default): scratch's, the library's."""
    cut = rows[:upto]
    return tuple(np.sum([r["steps_per_trial"][arm] for r in cut], axis=0) for arm in ("scratch", "library"))


def _amortization(rows: list[dict]) -> list[dict]:
    """The cumulative saving (stopping scratch's steps over the library's) after each task, with its 95 %
    bootstrap interval over trials: how the library pays as the stream goes on."""
    out = []
    for k in range(1, len(rows) + 1):
        scratch, library = _trial_totals(rows, k)
        ratio = float(scratch.sum() / library.sum()) if library.sum() else None
        interval = bootstrap_ratio(scratch, library) if library.sum() else None
        out.append({"tasks": k, "saving": ratio, "interval": interval})
    return out


def _transfer_interval(rows: list[dict]) -> tuple[float, float] | None:
    """The stream's forward transfer's 95 % bootstrap interval: trials resampled, the same for every task."""
    aucs = [(np.asarray(r["auc_per_trial"]["library"]), np.asarray(r["auc_per_trial"]["scratch"])) for r in rows]

    def transfer(picks: np.ndarray) -> np.ndarray:
        per_task = []
        for lib_auc, scr_auc in aucs:
            a, b = lib_auc[picks].mean(1), scr_auc[picks].mean(1)
            per_task.append(np.where(b < 1, (a - b) / np.where(b < 1, 1 - b, 1), np.nan))
        return np.nanmean(per_task, axis=0)

    return bootstrap_interval(transfer, len(aucs[0][0])) if aucs else None


def _how(solutions: list[Solution]) -> dict[str, int]:
    """How the library arm got each trial's skill: the action of the step that made the skill it kept."""
    out: dict[str, int] = {}
    for x in solutions:
        step = next(h for h in x.history if h.skill == x.skill)
        out[step.action] = out.get(step.action, 0) + 1
    return out


def _curve(solution: Solution, reference: float, random: float, cap: int, points: int = 200) -> np.ndarray:
    """The normalized check reward of the best skill so far, clipped to [0, 1], on ``points`` steps of [0, cap]
    (0 before solve has any skill: the random policy)."""
    grid = (np.arange(points) + 0.5) * cap / points
    marks = sorted((h.total_steps, h.reward) for h in solution.history)
    values = np.zeros(points)
    best = -np.inf
    for steps, reward in marks:
        best = max(best, reward)
        values[grid >= steps] = np.clip(over_random(best, reference, random) or 0.0, 0, 1)
    return values


def _test(exp: Experiment, plan: Stream, ref: dict[str, list[int]], library: list[list[Solution]],
          scratch: list[list[Solution]]) -> list[dict[str, dict]]:
    """The scale's test phase of every position's final skills, beside the reference and random, per arena."""
    groups: dict[tuple, Group] = {}
    arenas: dict[str, tuple] = {}
    for k, spec in enumerate(plan.tasks):
        arena = spec.resolve_arena(None)
        for arm, skills in (("library", [x.skill for x in library[k]]), ("scratch", [x.skill for x in scratch[k]]),
                            ("reference", ref[spec.name]), ("random", [None] * len(ref[spec.name]))):
            key = (k, arm)
            groups[key] = Group(spec.name, skills)
            arenas.setdefault(arena.name, (arena, []))[1].append(key)
    results = {}
    for arena, keys in arenas.values():
        results |= exp.test({key: groups[key] for key in keys}, arena)
    return [{arm: summary(results[(k, arm)]) for arm in ("library", "scratch", "reference", "random")}
            for k in range(len(plan.tasks))]
