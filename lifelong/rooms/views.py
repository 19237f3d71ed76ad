"""Typed records of what the library shows: the report, a task's and a skill's details, an evaluation.

Each is a frozen dataclass; ``to_dict()`` gives the plain JSON-ready data that ``--json`` prints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from lifelong.skills_db.models import BaselineRow, EvaluationRow, ExperimentRow, SkillRow, TaskRow


class Record:
    """Base of the view records: attribute access and ``to_dict()``."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, eq=True)
class EvaluationView(Record):
    """A skill's last evaluation, as the report shows it."""

    arena: str
    mean: float
    std: float
    trials: int
    task: str
    """The task whose reward was measured (a primitive's skill is also tested on its compounds')."""


@dataclass(frozen=True, eq=True)
class SkillView(Record):
    """One skill in the report."""

    id: int
    version: int
    origin: str
    method: str | None
    representation: int
    parents: list[str]
    """``"p1 v2 (constituent)"`` per parent."""
    budget: str | None
    """``"20x5000"`` (episodes x steps) for a trained or fine-tuned skill."""
    curve: list[float]
    """Training reward per episode."""
    last_evaluation: EvaluationView | None


@dataclass(frozen=True, eq=True)
class TaskView(Record):
    """A task in the report, with its skills."""

    name: str
    kind: str
    description: str
    constituents: list[str]
    skills: list[SkillView]
    measured_kind: dict | None = None
    """A compound's kind as ``diagnose`` last measured it (complementary, contradictory, disjoint, its shares)."""
    builtin: bool = False
    """A built-in task this knowledge base has not stored yet: every library has it, the first run stores it."""


@dataclass(frozen=True, eq=True)
class TaskInfo(Record):
    """A task's definition (arenas by name) and its skills (without their curves)."""

    name: str
    kind: str
    description: str
    reward: str | None
    features: list[str]
    scaffold_arena: str
    test_arena: str
    constituents: list[str]
    skills: list[SkillView]
    measured_kind: dict | None = None
    """A compound's kind as ``diagnose`` last measured it, or None."""

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["skills"] = [{k: v for k, v in skill.items() if k != "curve"} for skill in data["skills"]]
        return data


@dataclass(frozen=True, eq=True)
class Initialization(Record):
    id: int
    seed: int


@dataclass(frozen=True, eq=True)
class Parent(Record):
    skill: int
    task: str
    version: int
    role: str


@dataclass(frozen=True, eq=True)
class RunView(Record):
    """How a skill was trained."""

    episodes: int
    steps_per_episode: int
    episode_rewards: list[float]
    wall_time_s: float
    package_version: str
    machine: str


@dataclass(frozen=True, eq=True)
class StoredEvaluation(Record):
    task: str
    arena: str
    trials: int
    episodes: int
    steps: int
    mean: float
    std: float
    seeds: list[int] | None = None
    """Trial i started from seeds[i] (None: stored before seeds were kept)."""
    purpose: str | None = None
    """"test", or "check" (solve checking a start against its target); None: stored before it was kept."""
    draws: str | None = None
    """How the actions were drawn (:data:`lifelong.measure.trials.DRAWS`; ``per-trial+gaussian-drawn``: Gaussian
    skills drew instead of acting by their mean); None: stored before it was kept."""


@dataclass(frozen=True, eq=True)
class Baseline(Record):
    """The random policy on a task's reward, as ``evaluate --random`` stored it: a normalized score's zero."""

    task: str
    arena: str
    trials: int
    episodes: int
    steps: int
    mean: float
    std: float
    seeds: list[int]
    per_trial: list[float]
    """Each trial's mean reward per episode."""


@dataclass(frozen=True, eq=True)
class StoredExperiment(Record):
    """An experiment's result as the experiment stored it (its ``--json``), under the name of what it ran."""

    name: str
    experiment: str
    result: dict
    created_at: str


@dataclass(frozen=True, eq=True)
class SkillInfo(Record):
    """Everything stored about one skill except its weights."""

    id: int
    task: str
    version: int
    origin: str
    method: str | None
    coefficients: list[float] | None
    fidelity: float | None
    """For a distilled composition: the share of states whose most likely action its network keeps."""
    representation: int
    features: list[str]
    architecture: dict
    hyperparameters: dict
    seed: int | None
    arena: str
    tag: str | None
    actor_sha256: str
    critic_sha256: str
    initialization: Initialization | None
    parents: list[Parent]
    run: RunView | None
    evaluations: list[StoredEvaluation]
    created_at: str


@dataclass(frozen=True, eq=True)
class EvaluationSummary(Record):
    """What ``Library.evaluate`` returns: mean and std over trials of each trial's reward per episode."""

    task: str
    skill: int | None
    """None for the random policy."""
    arena: str
    trials: int
    episodes: int
    mean_reward_per_episode: float
    std_reward_per_episode: float
    per_trial: list[float]
    """Each trial's mean reward per episode."""


@dataclass(frozen=True, eq=True)
class ImportedBundle(Record):
    """What ``Library.import_skills`` did."""

    skills: dict[int, int]
    """The bundle's skill ids -> their ids in this library."""
    reused_skills: list[int]
    """Skills that were already here (same task, origin and weights): nothing was added for them."""
    tasks_added: list[str]
    tasks_reused: list[str]
    missing_rewards: list[str]
    """Reward references (``module:function``) this process cannot resolve: load the plugin that provides them
    (the ``lifelong.rewards`` entry-point group, or ``lifelong.register_reward``) before using those tasks."""


@dataclass(frozen=True)
class LibraryContents:
    """Everything stored, read at once for ``report --html``: every task and skill, the per-trial rewards of every
    evaluation (``trials[skill][i]``: the skill's i-th stored evaluation, a mean per trial), the random baselines
    and the experiments' results."""

    tasks: list[Any]
    """The stored tasks' definitions (:class:`lifelong.tasks.TaskSpec`), oldest first."""
    measured_kinds: dict[str, dict]
    skills: list[SkillInfo]
    trials: dict[int, list[list[float]]]
    baselines: list[Baseline]
    experiments: list[StoredExperiment]


def _last_evaluation(evaluations: Sequence[EvaluationRow]) -> EvaluationView | None:
    if not evaluations:
        return None
    last = evaluations[-1]
    return EvaluationView(last.arena, last.mean, last.std, last.trials, last.task)


def skill_view(k: SkillRow) -> SkillView:
    return SkillView(
        id=k.id, version=k.version, origin=k.origin, method=k.method, representation=k.representation,
        parents=[f"{p.parent.task.name} v{p.parent.version} ({p.role})" for p in k.parents],
        budget=f"{k.run.episodes}x{k.run.steps_per_episode}" if k.run else None,
        curve=list(k.run.episode_rewards) if k.run else [], last_evaluation=_last_evaluation(k.evaluations))


def task_views(rows: Sequence[TaskRow]) -> list[TaskView]:
    """The report's records from the eagerly loaded task rows of ``repository.report``."""
    return [TaskView(t.name, t.kind, t.description, [c.name for c in t.constituents],
                     [skill_view(k) for k in t.skills], t.measured_kind) for t in rows]


def skill_info(k: SkillRow) -> SkillInfo:
    run = k.run
    return SkillInfo(
        id=k.id, task=k.task.name, version=k.version, origin=k.origin, method=k.method,
        coefficients=k.coefficients, fidelity=k.fidelity, representation=k.representation, features=k.features,
        architecture=k.architecture, hyperparameters=k.hyperparameters, seed=k.seed, arena=k.arena, tag=k.tag,
        actor_sha256=k.actor_sha256, critic_sha256=k.critic_sha256,
        initialization=None if k.init is None else Initialization(k.init.id, k.init.seed),
        parents=[Parent(p.parent_id, p.parent.task.name, p.parent.version, p.role) for p in k.parents],
        run=None if run is None else RunView(run.episodes, run.steps_per_episode, run.episode_rewards,
                                             run.wall_time, run.package_version, run.machine),
        evaluations=[StoredEvaluation(e.task, e.arena, e.trials, e.episodes, e.steps_per_episode, e.mean, e.std,
                                      e.seeds, e.purpose, e.draws) for e in k.evaluations],
        created_at=k.created_at.isoformat())



def trial_means(per_trial: Sequence[Sequence[float]]) -> list[float]:
    """Each trial's mean reward per episode, from a stored row's per-episode rewards."""
    return [sum(t) / len(t) for t in per_trial]


def baseline(row: BaselineRow) -> Baseline:
    return Baseline(row.task, row.arena, row.trials, row.episodes, row.steps_per_episode, row.mean, row.std,
                    list(row.seeds), trial_means(row.per_trial))


def stored_experiment(row: ExperimentRow) -> StoredExperiment:
    return StoredExperiment(row.name, row.experiment, row.result, row.created_at.isoformat())
