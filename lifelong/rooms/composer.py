"""Composing stored skills: the checks before an operator runs (constituents, coefficients, requirements,
calibration), the operators' work in parallel, and storing each composed skill with its lineage."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from lifelong.agents.config import Budget
from lifelong.agents.learners import config_from_stored
from lifelong.agents.networks import state_arrays, state_tensors
from lifelong.arenas.robot_files import load_robot
from lifelong.composition import Composed, Constituent, check_requirements, checked_coefficients, compose, operator
from lifelong.composition.registry import refuse_continuous
from lifelong.errors import InputError
from lifelong.representation import validate_features
from lifelong.rooms.catalog import Catalog
from lifelong.rooms.evaluator import Evaluator
from lifelong.rooms.scheduler import parallel_map
from lifelong.rooms.store import Constituents, Store
from lifelong.rooms.training import ComposeRun, FineTuning, Trainer
from lifelong.tasks import TaskSpec


class Composer:
    """Composes skills of one knowledge base, training missing constituents with its trainer."""

    def __init__(self, store: Store, catalog: Catalog, trainer: Trainer, evaluator: Evaluator) -> None:
        self.store, self.catalog, self.trainer, self.evaluator = store, catalog, trainer, evaluator

    def compose(self, task: str, method: str = "1", coefficients: Sequence[float] | None = None,
                train_missing: bool = False, fine_tune: Budget | None = None, budget: Budget = Budget(20, 5000),
                seed: int = 0, executor: str = "process", workers: int | None = None,
                representation: int | None = None, fine_tuning: FineTuning | None = None,
                skills: Mapping[str, int | str] | None = None) -> int:
        """Compose ``task`` from its constituents' latest trained skills (training the missing ones first if
        allowed, in parallel), store it with its lineage, optionally fine-tune it (with ``fine_tuning``'s
        changes to the skill's hyperparameters; None: the robot's default); returns the final skill id. A second
        call trains nothing.

        ``method`` names an operator of ``lifelong.composition.OPERATORS``; ``representation`` defaults to the
        operator's own (2 for method 2, 1 for the others). ``skills`` names the skill (an id or run tag) to use
        for some constituents, by name, instead of their newest.
        """
        spec = self.catalog.task(task)
        if not spec.compound:
            raise InputError(f"task {task!r} is a primitive; only a compound (an AND or an OR) can be composed")
        op = operator(method)
        op.function_for(spec.kind)  # an operator with no meaning for this kind refuses before anything trains
        if load_robot(spec.robot).continuous:  # so does one with no meaning for continuous actions
            refuse_continuous(op)
        representation = op.representation if representation is None else representation
        runnable(spec)
        chosen = self._chosen(spec, skills or {})
        mark = self.store.last_skill_id()  # what another coordinator stores after this is reused, not retrained
        missing = [m for m in self.trainer.missing_primitives(task, representation) if m not in chosen]
        if missing and not train_missing:
            raise InputError(f"{task}: no trained skill (representation {representation}) for "
                             f"{', '.join(missing)}; train them or pass --train-missing")
        if missing:
            self.trainer.train_many(missing, budget, representation, seed, executor, workers, reuse_after=mark)
        ids = [chosen.get(c) or self.store.latest_skill_id(c, origin="trained", representation=representation)
               for c in spec.constituent_names]
        if fine_tune is not None:  # a fine-tuning that would be refused is refused before anything is composed
            config_from_stored(self.store.constituents(ids).hyperparameters)
        composed = self.compose_skills(task, ids, method, coefficients)
        if fine_tune is None:
            return composed
        return self.trainer.fine_tune(composed, fine_tune, seed, settings=fine_tuning)

    def _chosen(self, spec: TaskSpec, skills: Mapping[str, int | str]) -> dict[str, int]:
        """The skills named for constituents, checked: each name a constituent, each skill one of its skills."""
        out = {}
        for name, ref in skills.items():
            if name not in spec.constituent_names:
                raise InputError(f"{name} is not a constituent of {spec.name} "
                                 f"({', '.join(spec.constituent_names)})")
            found = self.store.skill_reference(ref)
            if found is None:
                raise InputError(f"no skill {ref!r} (give a skill id or an experiment's run tag)")
            if self.store.skill_task(found) != name:
                raise InputError(f"skill {found} is a skill of {self.store.skill_task(found)}, not of {name}")
            out[name] = found
        return out

    def compose_skills(self, task: str, skill_ids: Sequence[int], method: str = "1",
                       coefficients: Sequence[float] | None = None, tag: str | None = None) -> int:
        """Compose ``task`` from the given constituent skills (one per constituent) and store it with its
        lineage; returns the composed skill's id."""
        return self.compose_many([ComposeRun(task, tuple(skill_ids), method, coefficients, tag)], "inline")[0]

    def compose_many(self, runs: Sequence[ComposeRun], executor: str = "process",
                     workers: int | None = None, refused: dict[int, str] | None = None) -> list[int | None]:
        """Compose several skills, the operators' work in parallel (distilled operators take seconds each);
        every check runs first, here, and each result is stored as it comes back. Returns the composed
        skills' ids in the order of ``runs``. A run its operator refuses raises, before anything is composed;
        with ``refused`` it is skipped instead (None in the result), its reason kept under its index."""
        jobs: dict[int, CompositionJob] = {}
        for i, run in enumerate(runs):
            try:
                jobs[i] = self._composition(run)
            except InputError as exc:
                if refused is None:
                    raise
                refused[i] = str(exc)
        ids: dict[int, int] = {}
        order = sorted(jobs)

        def store(index: int, composed: Composed) -> None:
            i = order[index]
            run, sources = runs[i], jobs[i].sources
            if not all(np.isfinite(v).all() for net in (composed.actor, composed.critic) for v in net.values()):
                raise InputError(f"{run.task}: composing with coefficients {list(composed.coefficients)} gives "
                                 "weights that are not finite (they overflow); a composed parameter is Σ c_i θ_i, "
                                 "so give coefficients of a usual size (summing to 1 for a weighted average)")
            if run.tag is None:  # a composition is a pure function of its skills, operator and coefficients: the
                found = self.store.same_composition(run.task, run.method, run.skills, composed.coefficients)
                if found is not None:  # same ones again give the skill already stored
                    ids[i] = found
                    return
            composed = composed._replace(actor=state_tensors(composed.actor), critic=state_tensors(composed.critic))
            ids[i] = self.store.add_composed(run.task, composed, sources, run.method, run.skills, run.tag)

        # numpy across processes (networks.state_arrays says why)
        sent = [jobs[i]._replace(parts=[_portable(p) for p in jobs[i].parts], sources=None) for i in order]
        parallel_map(_compose_job, sent, executor, workers, store)
        return [ids.get(i) for i in range(len(runs))]

    def _composition(self, run: ComposeRun) -> CompositionJob:
        """What composing ``run`` needs, checked."""
        spec, op = self.catalog.task(run.task), operator(run.method)
        runnable(spec)
        sources = self.store.constituents(run.skills)
        op.function_for(spec.kind)  # an operator with no meaning for this kind of compound refuses it first
        if sorted(sources.tasks) != sorted(spec.constituent_names):
            raise InputError(f"{run.task} is {f' {spec.connective} '.join(spec.constituent_names)}; got skills of "
                             f"{', '.join(sorted(sources.tasks))}")
        coefficients = run.coefficients
        if coefficients is not None:  # numbers and finite, before any warning; the operator checks the rest
            coefficients = checked_coefficients(coefficients, negative=True)
        check_requirements(op, sources.parts)  # before the calibration, which may store an evaluation
        if op.calibrated and coefficients is None:
            coefficients = self._calibration(run.skills, sources.tasks)
        learners = sorted({p.learner for p in sources.parts})
        if len(learners) > 1:
            warnings.warn(f"{run.task}: composing skills of different learners ({', '.join(learners)}); the composed "
                          f"skill keeps the first constituent's configuration ({sources.parts[0].learner}), which a "
                          "fine-tuning of it trains with", stacklevel=3)
        if op.shared_init and not sources.shares_init:
            warnings.warn(f"{run.task}: the constituent skills do not share an initialization; averaging the weights "
                          "of independently initialised networks is known to fail (train them with one seed)",
                          stacklevel=3)
        if op.averages and _unnormalized(coefficients, len(sources.parts)):
            total = sum(coefficients)
            warnings.warn(f"{run.task}: the coefficients sum to {total:g}, so the composed parameters, Σ c_i θ_i, "
                          f"are {total:g} × a weighted average; divide the coefficients by their sum for one",
                          stacklevel=3)
        self.catalog.stored(spec)
        return CompositionJob(run.method, sources.parts, coefficients, spec.kind, sources)

    def _calibration(self, skill_ids: Sequence[int], tasks: Sequence[str]) -> list[float]:
        """Each skill's confidence (inverse temperature) from its newest stored evaluation on its own task; a
        skill never evaluated there is evaluated first (5 trials x 2 x 2,000 steps, stored)."""
        from lifelong.composition import confidence

        scores = []
        for skill_id in skill_ids:
            score = self.store.own_task_reward_per_step(skill_id)
            if score is None:
                summary = self.evaluator.evaluate(skill_id, trials=5, episodes=2, steps=2000)
                score = summary.mean_reward_per_episode / 2000
            scores.append(score)
        return [confidence(r) for r in scores]


def runnable(spec: TaskSpec) -> None:
    """Refuse a compound whose sensors or rewards this process lacks (a plugin not loaded), as evaluate and train
    do: the composed skill's feature columns are ordered by the registered sensors, so composing without them
    would store a different skill."""
    validate_features(spec.features, spec.robot)
    spec.reward_function()


class CompositionJob(NamedTuple):
    """One checked composition, as a worker runs it (``sources`` stays with the coordinator)."""

    method: str
    parts: list[Constituent]
    coefficients: Sequence[float] | None
    kind: str
    """The compound's kind: ``and`` or ``or``."""
    sources: Constituents | None


def _compose_job(job: CompositionJob) -> Composed:
    """One composition, a pure function of the constituents, run in a worker: numpy in, numpy out."""
    composed = compose(job.method, [_portable(p, state_tensors) for p in job.parts], job.coefficients, job.kind)
    return composed._replace(actor=state_arrays(composed.actor), critic=state_arrays(composed.critic))


def _unnormalized(coefficients: Sequence[float] | None, n: int) -> bool:
    """Checked coefficients, one per constituent and none negative (the operator refuses others), whose sum is
    not 1."""
    if coefficients is None or len(coefficients) != n or min(coefficients) < 0:
        return False
    return not math.isclose(sum(coefficients), 1.0, abs_tol=1e-6)


def _portable(part: Constituent, convert=state_arrays) -> Constituent:
    """A constituent's networks as numpy arrays (or, with ``convert=state_tensors``, back)."""
    init = None if part.init is None else (convert(part.init[0]), convert(part.init[1]))
    return part._replace(actor=convert(part.actor), critic=convert(part.critic), init=init)
