"""What every experiment does: train tagged runs (reusing stored ones) and run a test phase in which every
policy compared starts from the same seeds, reusing stored evaluations."""

from __future__ import annotations

import multiprocessing
from collections.abc import Hashable, Sequence
from typing import NamedTuple, TypeVar

import numpy as np

from lifelong.agents.networks import state_arrays
from lifelong.arenas import ArenaSpec, load_arena
from lifelong.composition import Operator
from lifelong.errors import InputError
from lifelong.experiments.keys import Group, RunTag
from lifelong.experiments.scales import Scale
from lifelong.library import Library
from lifelong.measure.trials import RANDOM, Policy, score_trials
from lifelong.profiles import profile
from lifelong.representation import FULL
from lifelong.rooms.scheduler import parallel_map
from lifelong.rooms.training import ComposeRun, FineTuning, TrainRun, default_fine_tuning
from lifelong.tasks import TaskSpec

PRIMITIVES = ("p1", "p2", "p3")
COMPOUNDS = ("C1", "C2", "C3", "C4")


class Suite(NamedTuple):
    """What the paper's tables run on for one robot (its profile's ``[suite]``, :mod:`lifelong.profiles`): its
    three primitives, its four compounds (C1-C4's pattern: 1^3, 2^3, 1^2, 1^2^3), where compounds are tested,
    how fine-tunings run and from which operators, and its built-in stream and limit files."""

    primitives: tuple[str, ...]
    compounds: tuple[str, ...]
    test_arena: str
    fine_tuning: FineTuning
    stream: str
    limit: str
    fine_tune_starts: tuple[str, ...]
    kinds: bool


def suite(robot: str) -> Suite:
    own = profile(robot)
    s = own.experiment_suite()
    return Suite(s.primitives, s.compounds, own.test_arena, default_fine_tuning(robot), s.stream, s.limit,
                 s.fine_tune_starts, s.kinds)


EVAL_SEED = 50_000
"""Test-phase seeds: trial i starts from seed 50,000 + i (plus the scale's first seed), for every policy compared
(same starts)."""

K = TypeVar("K", bound=Hashable)


class Experiment:
    """One experiment at one scale on one library."""

    def __init__(self, lib: Library, scale: Scale, executor: str, workers: int | None) -> None:
        self.lib, self.scale, self.executor, self.workers = lib, scale, executor, workers
        self.suite = suite(scale.robot)
        lib.add_builtin_tasks(scale.robot)

    def tag(self, tag: RunTag) -> str:
        if tag.scale != self.scale.name:
            raise InputError(f"run {tag} is not of scale {self.scale.name}")
        return str(tag)

    def train(self, runs: Sequence[tuple[RunTag, TrainRun]]) -> dict[RunTag, int]:
        """Train every run whose tag is not stored yet (in parallel); return tag -> skill id for all."""
        ids = self.lib.train_tagged([run for _, run in runs], self.scale.budget, self.executor, self.workers,
                                    self.scale.config)
        return {tag: ids[str(tag)] for tag, _ in runs}

    def run(self, tag: RunTag, representation: int, scaffolded: bool = True) -> tuple[RunTag, TrainRun]:
        """A run from scratch, seeded by its trial."""
        return tag, TrainRun(self.tag(tag), tag.task, representation, scaffolded, self.scale.seed(tag.trial))

    def primitives(self, names: Sequence[str] | None = None, representations: Sequence[int] = (FULL,)
                   ) -> dict[RunTag, int]:
        """Each primitive (default: the suite's) learned in its scaffold in every representation, trial i with
        seed i (:meth:`train`)."""
        trials, names = range(self.scale.trials), names or self.suite.primitives
        return self.train([self.run(RunTag.primitive(self.scale.name, p, True, rep, i), rep)
                           for rep in representations for p in names for i in trials])

    def scratch(self, compounds: Sequence[str] | None = None) -> dict[RunTag, int]:
        """Each compound (default: the suite's) learned from scratch in its training arena, trial i with seed i
        (:meth:`train`)."""
        trials, compounds = range(self.scale.trials), compounds or self.suite.compounds
        return self.train([self.run(RunTag.scratch(self.scale.name, c, i), FULL) for c in compounds for i in trials])

    def composed(self, task: str, op: Operator, primitives: dict[RunTag, int]) -> list[int]:
        """Trial i's composition of ``task`` by ``op`` from the primitives trained with seed i (stored under its
        tag, so a rerun composes nothing)."""
        return self.composed_many([(task, op)], primitives)[(task, op.label)]

    def composed_many(self, wanted: Sequence[tuple[str, Operator]], primitives: dict[RunTag, int],
                      refused: dict[tuple[str, str], str] | None = None) -> dict[tuple[str, str], list[int]]:
        """:meth:`composed` of every (task, operator), the compositions not stored yet made in parallel. With
        ``refused``, a (task, operator) the operator refuses for some trial is left out of the result and its
        reason kept there, instead of stopping the experiment."""
        s, runs, keys = self.scale, [], []
        for task, op in wanted:
            for i in range(s.trials):
                tag = self.tag(RunTag.composed(s.name, task, op.label, i))
                if self.lib.skill_id_by_tag(tag) is None:
                    sources = tuple(primitives[RunTag.primitive(s.name, p, True, op.representation, i)]
                                    for p in self.lib.task(task).constituent_names)
                    runs.append(ComposeRun(task, sources, op.name, tag=tag))
                    keys.append((task, op.label))
        reasons: dict[int, str] = {}
        self.lib.compose_many(runs, self.executor, self.workers, None if refused is None else reasons)
        for index, reason in reasons.items():
            refused.setdefault(keys[index], reason)
        out = {}
        for task, op in wanted:
            skills = [self.lib.skill_id_by_tag(self.tag(RunTag.composed(s.name, task, op.label, i)))
                      for i in range(s.trials)]
            if None in skills:
                if refused is None or (task, op.label) not in refused:
                    raise InputError(f"{task}: no stored composition by {op.label} for every trial")
                continue
            out[(task, op.label)] = skills
        return out

    def test(self, groups: dict[K, Group], arena: str | ArenaSpec | None = None) -> dict[K, np.ndarray]:
        """Test-phase per-episode rewards (trials x episodes) of every group, in the order of ``groups``, in
        ``arena`` (a name, or a task's own arena; default the suite's test arena). Stored evaluations are reused;
        new ones are stored as each share of robots finishes, so a test phase cut short resumes where it was."""
        s, arena = self.scale, arena or self.suite.test_arena
        name = arena.name if isinstance(arena, ArenaSpec) else arena
        seeds = [EVAL_SEED + s.seed(i) for i in range(s.trials)]
        # A trial depends only on its policy and seed (lifelong.measure.trials), so the test phase runs each distinct
        # (skill, seed) not stored yet once, scored on every task's reward it is tested on (a primitive alone on
        # each compound, the random policy on all), in batched worlds of at most SHARE_ROBOTS robots.
        scores: dict[tuple[str, int | None, int], list[float]] = {}
        robots: dict[tuple[int | None, int], set[str]] = {}
        for group in groups.values():
            for k, seed in zip(group.skills, seeds):
                if (group.reward, k, seed) in scores or group.reward in robots.get((k, seed), ()):
                    continue
                stored = None if k is None else self.lib.stored_evaluation(k, group.reward, name, s.test_episodes,
                                                                           s.test_steps, [seed], s.deterministic)
                if stored is None:
                    robots.setdefault((k, seed), set()).add(group.reward)
                else:
                    scores[(group.reward, k, seed)] = stored[0]
        shares = _shares(list(robots), self.workers or multiprocessing.cpu_count())
        jobs = []
        for share in shares:
            tasks = [self.lib.task(t) for t in sorted({t for robot in share for t in robots[robot]})]
            policies = [RANDOM if k is None else _numpy_weights(self.lib.policy(k)) for k, _ in share]
            jobs.append(WorkerShare(tasks, policies, [seed for _, seed in share], arena, s.test_episodes, s.test_steps,
                                    s.deterministic))

        def keep(index: int, result: list[list[list[float]]]) -> None:
            for task, per_robot in zip(jobs[index].tasks, result):
                for (k, seed), row in zip(shares[index], per_robot):
                    if task.name in robots[(k, seed)]:
                        scores[(task.name, k, seed)] = row
                        if k is not None:
                            self.lib.store_evaluation(k, task.name, name, [row], [seed], s.test_steps,
                                                      deterministic=s.deterministic)

        parallel_map(_run_share, jobs, self.executor, self.workers, on_result=keep)
        return {key: np.array([scores[(group.reward, k, seed)] for k, seed in zip(group.skills, seeds)])
                for key, group in groups.items()}


class WorkerShare(NamedTuple):
    """One worker's part of a test phase: its robots, and the tasks whose rewards score them."""

    tasks: list[TaskSpec]
    policies: list[Policy]
    seeds: list[int]
    arena: str | ArenaSpec
    episodes: int
    steps: int
    deterministic: bool = True


SHARE_ROBOTS = 128
"""The most robots in one test world: a share's evaluations are stored when it finishes, and a world of 128
Burger robots steps 85 % as fast per robot as one of 256 (``lifelong bench env`` at both sizes)."""


def _shares(items: list[K], workers: int) -> list[list[K]]:
    """``items`` cut, in order, into shares of (nearly) equal length: at least ``workers`` of them where there
    are as many items, and none longer than :data:`SHARE_ROBOTS`."""
    count = max(workers, -(-len(items) // SHARE_ROBOTS))
    size = max(1, -(-len(items) // count))  # at least 1: with every evaluation stored there are none
    return [items[start:start + size] for start in range(0, len(items), size)]


def _numpy_weights(policy: Policy) -> Policy:
    """``policy`` with numpy weights, to send to a worker process (networks.state_arrays says why)."""
    return policy._replace(actor=state_arrays(policy.actor))


def _run_share(share: WorkerShare) -> list[list[list[float]]]:
    """Per-episode rewards of every robot of a share under every one of its tasks' rewards, in one world."""
    world = share.arena if isinstance(share.arena, ArenaSpec) else load_arena(share.arena)
    return score_trials(share.policies, [t.reward_function() for t in share.tasks], world, share.episodes,
                        share.steps, share.seeds, share.deterministic).tolist()
