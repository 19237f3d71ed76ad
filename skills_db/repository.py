"""The repository API the rest of the code uses. Every function takes a Session; each write function is one
transaction (the caller's ``with session.begin()``), so a skill, its blobs, its lineage and its run are stored
together or not at all."""

from __future__ import annotations

import difflib
import platform
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

from lifelong.skills_db.errors import Conflict, CorruptWeights, NotFound
from lifelong.skills_db.models import (
    BaselineRow,
    EvaluationRow,
    ExperimentRow,
    InitRow,
    RunRow,
    SkillParent,
    SkillRow,
    TaskConstituent,
    TaskRow,
)
from lifelong.skills_db.weights import from_blob, sha256_of, to_blob
from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

if TYPE_CHECKING:
    import torch


def add_task(session: Session, spec: dict[str, Any], constituents: list[str] = ()) -> TaskRow:
    """Store a task from its spec dict (``name``, ``kind``, ``features``, arenas...) built on the named
    ``constituents`` (which must exist)."""
    if session.scalar(select(TaskRow.id).where(TaskRow.name == spec["name"])) is not None:
        raise Conflict(f"a task named {spec['name']!r} already exists; choose another name")
    parts = []
    for name in constituents:
        try:
            parts.append(get_task(session, name))
        except NotFound as exc:
            raise Conflict(f"task {spec['name']!r} is built on {name!r}, which is not in the library: "
                           f"add it first ({exc})") from None
    row = TaskRow(name=spec["name"], kind=spec["kind"], description=spec.get("description", ""),
                  reward=spec.get("reward"), features=list(spec["features"]),
                  scaffold_arena=spec["scaffold_arena"], test_arena=spec["test_arena"], spec=spec)
    session.add(row)
    session.flush()
    for part in parts:
        session.add(TaskConstituent(task_id=row.id, constituent_id=part.id))
    session.flush()
    return row


def find_task(session: Session, name: str) -> TaskRow | None:
    return session.scalar(select(TaskRow).where(TaskRow.name == name))


def get_task(session: Session, name: str) -> TaskRow:
    row = find_task(session, name)
    if row is None:
        names = list(session.scalars(select(TaskRow.name)))
        close = difflib.get_close_matches(name, names, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else f"; known tasks: {', '.join(names) or 'none'}"
        raise NotFound(f"no task named {name!r}{hint}")
    return row


def list_tasks(session: Session) -> list[TaskRow]:
    return list(session.scalars(select(TaskRow).order_by(TaskRow.id)))


@dataclass(frozen=True)
class NewSkill:
    """Everything a skill row needs, as plain data."""

    origin: str
    representation: int
    features: list[str]
    architecture: dict
    hyperparameters: dict
    arena: str
    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    seed: int | None = None
    method: str | None = None
    coefficients: list[float] | None = None
    fidelity: float | None = None
    init_id: int | None = None
    tag: str | None = None


@dataclass(frozen=True)
class NewRun:
    episodes: int
    steps_per_episode: int
    episode_rewards: list[float]
    steps: int
    wall_time: float
    package_version: str
    machine: str = ""
    """Where the run trained; empty: this machine."""


def add_skill(session: Session, task_name: str, skill: NewSkill, parents: list[tuple[int, str]] = (),
              run: NewRun | None = None) -> SkillRow:
    """Store a skill with its lineage (``(parent skill id, role)``) and its run, as the next version."""
    task = get_task(session, task_name)
    version = next_version(session, task)
    actor_blob, actor_sha = to_blob(skill.actor)
    critic_blob, critic_sha = to_blob(skill.critic)
    row = SkillRow(task_id=task.id, version=version, origin=skill.origin, method=skill.method,
                   coefficients=skill.coefficients, fidelity=skill.fidelity, representation=skill.representation,
                   features=skill.features,
                   architecture=skill.architecture, hyperparameters=skill.hyperparameters, seed=skill.seed,
                   arena=skill.arena, actor_weights=actor_blob, actor_sha256=actor_sha, critic_weights=critic_blob,
                   critic_sha256=critic_sha, init_id=skill.init_id, tag=skill.tag)
    for position, (parent_id, role) in enumerate(parents):
        if session.get(SkillRow, parent_id) is None:
            raise Conflict(f"parent skill {parent_id} does not exist")
        row.parents.append(SkillParent(parent_id=parent_id, role=role, position=position))
    if run is not None:
        row.run = RunRow(episodes=run.episodes, steps_per_episode=run.steps_per_episode,
                         episode_rewards=run.episode_rewards, steps=run.steps, wall_time=run.wall_time,
                         package_version=run.package_version, machine=(run.machine or platform.node())[:128])
    session.add(row)
    session.flush()
    return row


def next_version(session: Session, task: TaskRow) -> int:
    """The version a new skill of ``task`` gets. Read and taken in one step: on a server the task's row stays
    locked until the transaction ends, so coordinators storing skills of one task at once queue instead of
    taking the same number (SQLite's BEGIN IMMEDIATE already serialises writers; SQLAlchemy omits the clause)."""
    session.execute(select(TaskRow.id).where(TaskRow.id == task.id).with_for_update())
    return (session.scalar(select(func.max(SkillRow.version)).where(SkillRow.task_id == task.id)) or 0) + 1


def add_initialization(session: Session, features: list[str], architecture: dict, seed: int,
                       actor: dict[str, torch.Tensor], critic: dict[str, torch.Tensor]) -> InitRow:
    """Store an initial network once; the same weights return the existing row."""
    actor_blob, _ = to_blob(actor)
    critic_blob, _ = to_blob(critic)
    digest = sha256_of(actor_blob + critic_blob)
    row = session.scalar(select(InitRow).where(InitRow.sha256 == digest))
    if row is None:
        row = InitRow(features=features, architecture=architecture, seed=seed, actor_weights=actor_blob,
                      critic_weights=critic_blob, sha256=digest)
        session.add(row)
        session.flush()
    return row


def load_initialization(init: InitRow) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """(actor, critic) of a stored initial network, verified against its sha256."""
    what = f"initialization {init.id}"
    if sha256_of(init.actor_weights + init.critic_weights) != init.sha256:
        raise CorruptWeights(f"{what}: stored weights do not match their sha256; retrain the skills built on it")
    return (from_blob(init.actor_weights, sha256_of(init.actor_weights), what),
            from_blob(init.critic_weights, sha256_of(init.critic_weights), what))


def get_skill(session: Session, skill_id: int) -> SkillRow:
    row = session.get(SkillRow, skill_id)
    if row is None:
        raise NotFound(f"no skill with id {skill_id}")
    return row


def skill_by_tag(session: Session, tag: str) -> SkillRow | None:
    """The skill stored under a run tag, if any (how interrupted experiments resume)."""
    return session.scalar(select(SkillRow).where(SkillRow.tag == tag).limit(1))


def find_evaluation(session: Session, skill_id: int, task: str, arena: str, episodes: int, steps: int,
                    seeds: list[int], draws: str | None = None) -> EvaluationRow | None:
    """An evaluation already stored for exactly this skill, task reward, arena, length, seeds and draws."""
    rows = session.scalars(select(EvaluationRow).where(
        EvaluationRow.skill_id == skill_id, EvaluationRow.task == task, EvaluationRow.arena == arena,
        EvaluationRow.episodes == episodes, EvaluationRow.steps_per_episode == steps,
        EvaluationRow.draws.is_(None) if draws is None else EvaluationRow.draws == draws))
    return next((r for r in rows if r.seeds == seeds), None)


def latest_skill(session: Session, task_name: str, origin: str | None = None, method: str | None = None,
                 representation: int | None = None) -> SkillRow | None:
    """The newest skill of a task, optionally of one origin / method / representation."""
    task = get_task(session, task_name)
    query = select(SkillRow).where(SkillRow.task_id == task.id, SkillRow.status == "ready")
    if origin is not None:
        query = query.where(SkillRow.origin == origin)
    if method is not None:
        query = query.where(SkillRow.method == method)
    if representation is not None:
        query = query.where(SkillRow.representation == representation)
    return session.scalar(query.order_by(SkillRow.version.desc()).limit(1))


def same_run(session: Session, task_name: str, representation: int, seed: int, arena: str, hyperparameters: dict,
             episodes: int, steps_per_episode: int) -> SkillRow | None:
    """The newest skill trained from scratch for a task with exactly these settings, if any."""
    task = get_task(session, task_name)
    rows = session.scalars(select(SkillRow).join(RunRow).where(
        SkillRow.task_id == task.id, SkillRow.origin == "trained", SkillRow.representation == representation,
        SkillRow.seed == seed, SkillRow.arena == arena, RunRow.episodes == episodes,
        RunRow.steps_per_episode == steps_per_episode).order_by(SkillRow.version.desc()))
    return next((r for r in rows if r.hyperparameters == hyperparameters), None)


def same_composition(session: Session, task_name: str, method: str, parents: list[int],
                     coefficients: list[float]) -> SkillRow | None:
    """The oldest untagged skill of ``task_name`` composed by ``method`` from exactly these constituent skills,
    in this order, with these coefficients (a composition is a pure function of them: the same skill)."""
    task = find_task(session, task_name)
    if task is None:
        return None
    rows = session.scalars(select(SkillRow).where(
        SkillRow.task_id == task.id, SkillRow.origin == "composed", SkillRow.method == method,
        SkillRow.tag.is_(None)).order_by(SkillRow.version).options(selectinload(SkillRow.parents)))
    return next((r for r in rows if r.coefficients == coefficients
                 and [p.parent_id for p in sorted(r.parents, key=lambda p: p.position)] == parents), None)


def load_actor(skill: SkillRow) -> dict[str, torch.Tensor]:
    """The actor's state dict alone, verified: all that evaluation needs (a skill stored without a critic is
    still evaluated)."""
    return from_blob(skill.actor_weights, skill.actor_sha256, _named(skill) + " actor")


def load_weights(skill: SkillRow) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """(actor, critic) state dicts, verified against their sha256; an empty critic is ``{}``."""
    return load_actor(skill), from_blob(skill.critic_weights, skill.critic_sha256, _named(skill) + " critic")


def _named(skill: SkillRow) -> str:
    return f"skill {skill.id} ({skill.task.name} v{skill.version})"


def add_evaluation(session: Session, skill_id: int, arena: str, per_trial: list[list[float]], seeds: list[int],
                   steps_per_episode: int, task: str | None = None, draws: str | None = None,
                   purpose: str | None = None) -> EvaluationRow:
    """Store every per-episode reward of every trial; mean and std are over the trials' averages."""
    skill = get_skill(session, skill_id)
    row = EvaluationRow(skill_id=skill.id, task=task or skill.task.name, arena=arena,
                        steps_per_episode=steps_per_episode, per_trial=per_trial, seeds=seeds, draws=draws,
                        purpose=purpose, **_over_trials(per_trial))
    session.add(row)
    session.flush()
    return row


def _over_trials(per_trial: list[list[float]]) -> dict[str, Any]:
    """What a stored test records of its per-episode rewards: trials, episodes, and the mean and std over the
    trials' averages."""
    import numpy as np

    trial_means = np.array([np.mean(t) for t in per_trial])
    return {"trials": len(per_trial), "episodes": len(per_trial[0]), "mean": float(trial_means.mean()),
            "std": float(trial_means.std())}


def add_baseline(session: Session, task: str, arena: str, per_trial: list[list[float]], seeds: list[int],
                 steps_per_episode: int) -> BaselineRow:
    """Store the random policy's rewards on ``task`` once per setting: the same seeds give the same rewards."""
    same = session.scalars(select(BaselineRow).where(
        BaselineRow.task == task, BaselineRow.arena == arena, BaselineRow.episodes == len(per_trial[0]),
        BaselineRow.steps_per_episode == steps_per_episode)).all()
    for row in same:
        if row.seeds == seeds:
            return row
    row = BaselineRow(task=task, arena=arena, steps_per_episode=steps_per_episode, per_trial=per_trial, seeds=seeds,
                      **_over_trials(per_trial))
    session.add(row)
    session.flush()
    return row


def save_experiment(session: Session, name: str, experiment: str, result: dict) -> ExperimentRow:
    """Keep an experiment's result under ``name``, replacing the one a former run of it kept."""
    row = session.scalar(select(ExperimentRow).where(ExperimentRow.name == name))
    if row is None:
        row = ExperimentRow(name=name, experiment=experiment, result=result)
        session.add(row)
    else:
        row.experiment, row.result, row.created_at = experiment, result, datetime.now(UTC)
    session.flush()
    return row


def site(session: Session) -> tuple[list[TaskRow], list[SkillRow], list[BaselineRow], list[ExperimentRow]]:
    """Everything ``report --html`` shows, in a few queries (eager-loaded, so rendering issues no more)."""
    tasks = list(session.scalars(select(TaskRow).order_by(TaskRow.id).options(selectinload(TaskRow.constituents))))
    skills = list(session.scalars(select(SkillRow).order_by(SkillRow.id).options(
        selectinload(SkillRow.task), selectinload(SkillRow.init), selectinload(SkillRow.run),
        selectinload(SkillRow.evaluations), selectinload(SkillRow.parents).selectinload(SkillParent.parent)
        .selectinload(SkillRow.task))))
    baselines = list(session.scalars(select(BaselineRow).order_by(BaselineRow.id)))
    experiments = list(session.scalars(select(ExperimentRow).order_by(ExperimentRow.name)))
    return tasks, skills, baselines, experiments


def report(session: Session) -> list[TaskRow]:
    """Everything the library report shows, in one query: tasks, constituents, skills, lineage, runs and
    evaluations (eager-loaded, so rendering issues no further queries)."""
    return list(session.scalars(
        select(TaskRow).order_by(TaskRow.id).options(
            selectinload(TaskRow.constituents),
            selectinload(TaskRow.skills).selectinload(SkillRow.parents).selectinload(SkillParent.parent)
            .selectinload(SkillRow.task),
            selectinload(TaskRow.skills).selectinload(SkillRow.run),
            selectinload(TaskRow.skills).selectinload(SkillRow.evaluations))))
