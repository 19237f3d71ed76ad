"""The library's side of the knowledge base: sessions, error translation, and every read and write the facade,
the trainer and the experiments share. What crosses out of here is library data (task specs, policies, typed
records), never an ORM row, so no caller holds a session open.
"""

from __future__ import annotations

import hashlib
import math
import socket
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib.metadata import version as package_version
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import sqlalchemy.exc
from sqlalchemy import select
from sqlalchemy.orm import Session

from lifelong import skills_db
from lifelong.agents.config import A2CConfig, Budget, TrainResult
from lifelong.arenas.robot_files import EPUCK
from lifelong.errors import InputError, LifelongError
from lifelong.measure.policy import Policy, draws_label
from lifelong.rooms.checkpoints import Lock, holder_alive, me
from lifelong.rooms.views import (
    ImportedBundle,
    LibraryContents,
    SkillInfo,
    TaskView,
    baseline,
    skill_info,
    stored_experiment,
    task_views,
    trial_means,
)
from lifelong.skills_db import NewRun, NewSkill
from lifelong.skills_db import repository as repo
from lifelong.skills_db.models import EvaluationRow, LeaseRow, RunRow, SkillRow, TaskRow
from lifelong.tasks import TaskSpec, resolve_reward

if TYPE_CHECKING:  # the learner, its networks and composition load where weights are made or read
    import torch

    from lifelong.composition import Composed, Constituent
    from lifelong.rooms.scheduler import TrainJob


class Constituents(NamedTuple):
    """Stored skills loaded for composition, with what the composed skill inherits from them."""

    parts: list[Constituent]
    tasks: list[str]
    architecture: dict
    hyperparameters: dict
    representation: int
    shares_init: bool
    """One seed and width: one full initial network (representation 2 cuts columns from it)."""


class LeaseHolder(NamedTuple):
    """The coordinator that holds a run's lease: where it runs, and when it took the run (epoch seconds)."""

    host: str
    pid: int
    taken: float | None

    def __str__(self) -> str:
        when = "" if self.taken is None else f", started {time.strftime('%H:%M:%S', time.localtime(self.taken))}"
        return f"{self.host}:{self.pid}{when}"


class CompositionScore(NamedTuple):
    """How one composed skill scored on its own compound (mean reward per step of one stored evaluation)."""

    task: str
    constituents: int
    method: str
    reward_per_step: float
    kind: str = "and"
    """The compound's kind: ``and`` or ``or``."""
    and_reward: str = "mean"
    """An AND's reward: its constituents' ``mean`` or ``min``."""


class StartingPoint(NamedTuple):
    """A stored skill as the start of a fine-tuning run."""

    task: TaskSpec
    representation: int
    config: A2CConfig
    weights: tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]
    features: tuple[str, ...]
    init_id: int | None = None
    """The initial networks the skill descends from (a fine-tuned run keeps them: composing two fine-tuned
    skills of one seed still averages networks of one initialization)."""


class Store:
    """One knowledge base. ``db`` is a path or SQLAlchemy URL (default ``$LIFELONG_DB`` or ``./skills.db``)."""

    def __init__(self, db: str | None = None) -> None:
        try:
            self.engine = skills_db.open_engine(db)
        except skills_db.SchemaTooNew as exc:
            raise InputError(str(exc)) from None
        except sqlalchemy.exc.DatabaseError as exc:
            if "not a database" in str(exc):
                raise InputError(f"{skills_db.shown_url(db)!r} is not a lifelong knowledge base (not an SQLite "
                                 "database); give --db a new path or an existing knowledge base") from None
            raise _cannot_open(db, exc.orig) from None
        except (sqlalchemy.exc.ArgumentError, ModuleNotFoundError) as exc:
            raise _cannot_open(db, exc) from None

    def close(self) -> None:
        """Close every connection (SQLite checkpoints its write-ahead log then); the store can still reopen."""
        self.engine.dispose()

    @property
    def checkpoint_dir(self) -> Path:
        """Where training leaves the checkpoints of interrupted runs: beside a SQLite file (``skills.db`` →
        ``skills.db.checkpoints/``), so that a resume finds them from any working directory; for a server URL,
        a folder named for it under ``~/.cache/lifelong/checkpoints``."""
        url = self.engine.url
        if url.get_backend_name() == "sqlite" and url.database and url.database != ":memory:":
            database = Path(url.database).expanduser().resolve()
            return database.with_name(database.name + ".checkpoints")
        digest = hashlib.sha256(url.render_as_string(hide_password=True).encode()).hexdigest()[:16]
        return Path.home() / ".cache" / "lifelong" / "checkpoints" / digest

    @property
    def lease_dir(self) -> Path | None:
        """For a SQLite file, where the leases are (``skills.db`` → ``skills.db.leases/``): coordinators of one
        SQLite file share its machine, and a lease file leaves the database itself untouched, byte for byte,
        by a run that fails. None for a server, whose leases are rows of its ``leases`` table."""
        url = self.engine.url
        if url.get_backend_name() == "sqlite" and url.database and url.database != ":memory:":
            database = Path(url.database).expanduser().resolve()
            return database.with_name(database.name + ".leases")
        return None

    @contextmanager
    def write(self) -> Iterator[Session]:
        """A session in one transaction: everything written in it is stored together or not at all."""
        with Session(self.engine) as session, session.begin(), _translated():
            yield session

    @contextmanager
    def read(self) -> Iterator[Session]:
        with Session(self.engine) as session, _translated():
            yield session

    # --- tasks ----------------------------------------------------------------------------------------------

    def add_task(self, spec: TaskSpec) -> None:
        try:
            with self.write() as s:
                repo.add_task(s, spec.model_dump(mode="json"), list(spec.constituent_names))
        except sqlalchemy.exc.IntegrityError:  # another coordinator stored one of that name since we looked
            raise InputError(f"a task named {spec.name!r} already exists; choose another name") from None

    def find_task(self, name: str) -> TaskSpec | None:
        with self.read() as s:
            row = repo.find_task(s, name)
            return None if row is None else TaskSpec.model_validate(row.spec)

    def get_task(self, name: str) -> TaskSpec:
        """The task ``name``; a clear error (with close names) if there is none."""
        with self.read() as s:
            return TaskSpec.model_validate(repo.get_task(s, name).spec)

    def tasks(self) -> list[TaskSpec]:
        with self.read() as s:
            return [TaskSpec.model_validate(t.spec) for t in repo.list_tasks(s)]

    def set_measured_kind(self, task: str, kind: dict) -> None:
        """Record a compound's kind as ``diagnose`` measured it (the report and ``show`` carry it); the task's
        definition, and so its identity, is untouched."""
        with self.write() as s:
            repo.get_task(s, task).measured_kind = kind

    def measured_kind(self, task: str) -> dict | None:
        with self.read() as s:
            row = repo.find_task(s, task)
            return None if row is None else row.measured_kind

    # --- skills ---------------------------------------------------------------------------------------------

    def add_initialization(self, features: Sequence[str], hidden: int, seed: int, robot: str = EPUCK,
                           weight_init: str = "torch") -> int:
        """Record the initial networks a run with ``seed`` starts from (once per distinct weights); their head is
        ``robot``'s (a Gaussian one for continuous actions)."""
        with self.write() as s:
            return self._initialization(s, features, hidden, seed, robot, weight_init)

    @staticmethod
    def _initialization(session, features: Sequence[str], hidden: int, seed: int, robot: str = EPUCK,
                        weight_init: str = "torch") -> int:
        from lifelong.agents.networks import architecture, initial_networks, robot_head

        actor, critic = initial_networks(features, hidden, seed, robot_head(robot), weight_init=weight_init)
        return repo.add_initialization(session, list(features), architecture(actor), seed, actor.state_dict(),
                                       critic.state_dict()).id

    def add_trained(self, job: TrainJob, result: TrainResult, origin: str,
                    parents: Sequence[tuple[int, str]] = ()) -> int:
        """Store a finished job's skill with its run, lineage and (trained from scratch) the initial networks it
        started from, in one transaction: a run that fails stores nothing at all."""
        run = NewRun(job.budget.episodes, job.budget.steps, result.episode_rewards, result.steps,
                     result.wall_time, package_version("lifelong"), result.machine)

        def write() -> int:
            with self.write() as s:
                init_id = job.init_id
                if init_id is None and job.init is None:
                    init_id = self._initialization(s, job.features, job.config.hidden, job.seed, job.task.robot,
                                                   job.config.weight_init)
                skill = NewSkill(origin=origin, representation=job.representation, features=list(job.features),
                                 architecture=result.architecture, hyperparameters=job.config.stored(),
                                 arena=job.task.arena(job.scaffolded).name, actor=result.actor,
                                 critic=result.critic, seed=job.seed, init_id=init_id, tag=job.tag)
                return repo.add_skill(s, job.task.name, skill, list(parents), run).id

        try:
            return write()
        except sqlalchemy.exc.IntegrityError:  # another coordinator stored the same initial network since
            return write()

    def add_composed(self, task: str, composed: Composed, sources: Constituents, method: str,
                     skill_ids: Sequence[int], tag: str | None = None) -> int:
        """Store a composed skill; its parents are the constituent skills, in order. Its hyperparameters are the
        first constituent's (what a fine-tuning trains it with), with the hidden widths its network really has
        (an ensemble's or a distilled operator's network is wider)."""
        from lifelong.agents.networks import state_architecture

        arch = state_architecture(composed.actor, sources.architecture)
        hyperparameters = dict(sources.hyperparameters)
        if "hidden" in hyperparameters and "hidden" in arch:
            hyperparameters["hidden"] = arch["hidden"]
        with self.write() as s:
            return repo.add_skill(s, task, NewSkill(
                origin="composed", representation=sources.representation, features=list(composed.features),
                architecture=arch,
                hyperparameters=hyperparameters, arena="-", actor=composed.actor, critic=composed.critic,
                method=method, coefficients=list(composed.coefficients), fidelity=composed.fidelity, tag=tag),
                parents=[(i, "constituent") for i in skill_ids]).id

    def same_composition(self, task: str, method: str, skill_ids: Sequence[int],
                         coefficients: Sequence[float]) -> int | None:
        """An untagged skill of ``task`` already composed by ``method`` from these skills and coefficients."""
        with self.read() as s:
            row = repo.same_composition(s, task, method, list(skill_ids), [float(c) for c in coefficients])
            return None if row is None else row.id

    def constituents(self, skill_ids: Sequence[int]) -> Constituents:
        """Load skills (weights verified) to compose them."""
        from lifelong.composition import Constituent

        with self.read() as s:
            skills = [repo.get_skill(s, i) for i in skill_ids]
            parts = [Constituent(*repo.load_weights(k), tuple(k.features),
                                 repo.load_initialization(k.init) if k.init else None,
                                 k.hyperparameters.get("entropy_coef"), k.hyperparameters.get("learner", "a2c"))
                     for k in skills]
            shares_init = all(k.init is not None for k in skills) and len(
                {(k.init.seed, str(k.init.architecture["hidden"]), k.hyperparameters.get("weight_init", "torch"))
                 for k in skills}) == 1
            return Constituents(parts, [k.task.name for k in skills], skills[0].architecture,
                                skills[0].hyperparameters, skills[0].representation, shares_init)

    def starting_point(self, skill_id: int) -> StartingPoint:
        """A stored skill's task, settings and weights, to continue training it."""
        with self.read() as s:
            skill = repo.get_skill(s, skill_id)
            from lifelong.agents.learners import config_from_stored

            config = config_from_stored({**skill.hyperparameters, "hidden": skill.architecture["hidden"]})
            return StartingPoint(TaskSpec.model_validate(skill.task.spec), skill.representation, config,
                                 repo.load_weights(skill), tuple(skill.features), skill.init_id)

    def trained_with(self, skill_id: int) -> tuple[dict, Budget]:
        """The hyperparameters and budget a trained skill was stored with."""
        with self.read() as s:
            skill = repo.get_skill(s, skill_id)
            return skill.hyperparameters, Budget(skill.run.episodes, skill.run.steps_per_episode)

    def same_run(self, job: TrainJob) -> int | None:
        """A stored skill trained from scratch exactly as ``job`` would train, if any."""
        with self.read() as s:
            if repo.find_task(s, job.task.name) is None:
                return None
            row = repo.same_run(s, job.task.name, job.representation, job.seed, job.task.arena(job.scaffolded).name,
                                job.config.stored(), job.budget.episodes, job.budget.steps)
            return None if row is None else row.id

    # --- leases: one coordinator trains a run, the others wait for it ---------------------------------------

    def take_lease(self, key: str) -> bool:
        """Claim the run ``key`` for this process; False where a live coordinator holds it: one whose lease was
        renewed within ``LEASE_TTL`` seconds and, on this host, whose process (the same pid, started at the same
        time: not one that was given its pid since) still runs."""
        if self.lease_dir is not None:
            return Lock(self.lease_dir / key, LEASE_TTL).acquire()
        mine = me()
        for _ in range(2):
            try:
                with self.write() as s:
                    now = time.time()
                    s.add(LeaseRow(key=key, host=mine["host"], pid=mine["pid"], started=mine["started"],
                                   taken_at=now, renewed_at=now))
                return True
            except sqlalchemy.exc.IntegrityError:
                with self.write() as s:
                    held = s.get(LeaseRow, key)
                    if held is not None and _mine(held):
                        return True  # this process holds it already (another job of one batch): still ours
                    if held is not None and _live(held):
                        return False
                    if held is not None:
                        s.delete(held)  # expired, or its holder died: take it over
        return False

    def renew_leases(self, keys: Sequence[str]) -> None:
        """The holder's heartbeat: a lease not renewed for ``LEASE_TTL`` seconds has expired."""
        if self.lease_dir is not None:
            for key in keys:
                Lock(self.lease_dir / key, LEASE_TTL).renew()
            return
        with self.write() as s:
            for row in s.scalars(select(LeaseRow).where(LeaseRow.key.in_(list(keys)))):
                if _mine(row):
                    row.renewed_at = time.time()

    def release_leases(self, keys: Sequence[str]) -> None:
        if self.lease_dir is not None:
            for key in keys:
                lock = Lock(self.lease_dir / key, LEASE_TTL)
                if not lock.held_by_another():
                    lock.release()
            return
        if not keys:
            return
        with self.write() as s:
            for row in s.scalars(select(LeaseRow).where(LeaseRow.key.in_(list(keys)))):
                if _mine(row):
                    s.delete(row)

    def lease_holder(self, key: str) -> LeaseHolder | None:
        """The live coordinator other than this one that holds ``key``, if any."""
        if self.lease_dir is not None:
            lock = Lock(self.lease_dir / key, LEASE_TTL)
            held = lock.held()
            if held is None or not lock.held_by_another():
                return None
            return LeaseHolder(str(held.get("host")), int(held.get("pid", 0)), held.get("taken"))
        with self.read() as s:
            row = s.get(LeaseRow, key)
            if row is None or not _live(row) or _mine(row):
                return None
            return LeaseHolder(row.host, row.pid, row.taken_at)

    def lease_held(self, key: str) -> bool:
        """Whether a live coordinator other than this one holds ``key``."""
        return self.lease_holder(key) is not None

    def last_skill_id(self) -> int:
        """The newest skill's id (0 in an empty library): a watermark for what is stored after it."""
        with self.read() as s:
            return int(s.scalar(select(sqlalchemy.func.max(SkillRow.id))) or 0)

    def skill_count(self) -> int:
        with self.read() as s:
            return int(s.scalar(select(sqlalchemy.func.count(SkillRow.id))))

    def skill_exists(self, skill_id: int) -> bool:
        with self.read() as s:
            return s.get(SkillRow, skill_id) is not None

    def skill_task(self, skill_id: int) -> str:
        """The name of the task a skill was made for."""
        with self.read() as s:
            return repo.get_skill(s, skill_id).task.name

    def skill_id_by_tag(self, tag: str) -> int | None:
        with self.read() as s:
            row = repo.skill_by_tag(s, tag)
            return None if row is None else row.id

    def skill_reference(self, reference: str | int) -> int | None:
        """The skill a reference names: an id, or an experiment's run tag (tags hold a '/', task names cannot);
        None for anything else, which is a task name."""
        if isinstance(reference, int) or reference.isdigit():
            return int(reference)
        if "/" not in reference:
            return None
        skill = self.skill_id_by_tag(reference)
        if skill is None:
            raise InputError(f"no skill has the run tag {reference!r} (`lifelong show ID` prints a skill's tag)")
        return skill

    def constituent_skills(self, skill_id: int) -> dict[str, int] | None:
        """The constituent skills a skill was composed from, by task, through any fine-tuning of it; None for a
        skill that was not composed."""
        seen = skill_id
        while True:
            info = self.skill_info(seen)
            parents = [p for p in info.parents if p.role == "constituent"]
            if parents:
                return {p.task: p.skill for p in parents}
            earlier = [p for p in info.parents if p.role == "fine-tuned-from"]
            if not earlier:
                return None
            seen = earlier[0].skill

    def latest_skill_id(self, task: str, origin: str | None = None, method: str | None = None,
                        representation: int | None = None) -> int | None:
        with self.read() as s:
            if repo.find_task(s, task) is None:  # a paper task not stored yet has no skill
                return None
            row = repo.latest_skill(s, task, origin, method, representation)
            return None if row is None else row.id

    def task_skill_ids(self, task: str, newest: int = 20, origin: str | None = None) -> list[int]:
        """The ids of a task's ``newest`` skills (of ``origin``, if given), newest first."""
        query = select(SkillRow.id).join(TaskRow, SkillRow.task_id == TaskRow.id).where(TaskRow.name == task)
        if origin is not None:
            query = query.where(SkillRow.origin == origin)
        query = query.order_by(SkillRow.id.desc()).limit(newest)
        with self.read() as s:
            return list(s.scalars(query))

    def training_curve(self, skill_id: int) -> list[float]:
        with self.read() as s:
            skill = repo.get_skill(s, skill_id)
            return list(skill.run.episode_rewards) if skill.run else []

    def policy(self, skill_id: int) -> Policy:
        with self.read() as s:
            skill = repo.get_skill(s, skill_id)
            robot = skill.task.scaffold_arena.get("robot") or EPUCK
            return Policy(repo.load_actor(skill), skill.architecture, tuple(skill.features), robot)

    # --- evaluations ----------------------------------------------------------------------------------------

    def add_evaluation(self, skill_id: int, task: str, arena: str, per_trial: list[list[float]],
                       seeds: list[int], steps: int, purpose: str = "test", deterministic: bool = True) -> None:
        """``purpose``: "test", or "check" (solve's checks against a target, on seeds of their own);
        ``deterministic``: whether Gaussian skills acted by their mean (stored as the evaluation's draws)."""
        with self.write() as s:
            repo.add_evaluation(s, skill_id, arena, per_trial, seeds, steps, task, draws_label(deterministic), purpose)

    def stored_evaluation(self, skill_id: int, task: str, arena: str, episodes: int, steps: int,
                          seeds: list[int], deterministic: bool = True) -> list[list[float]] | None:
        """Per-trial rewards of an evaluation already stored with exactly these settings and today's draws."""
        with self.read() as s:
            row = repo.find_evaluation(s, skill_id, task, arena, episodes, steps, seeds, draws_label(deterministic))
            return None if row is None else row.per_trial

    def own_task_reward_per_step(self, skill_id: int) -> float | None:
        """Mean reward per step of the skill's newest stored evaluation on its own task (None: never evaluated)."""
        with self.read() as s:
            skill = repo.get_skill(s, skill_id)
            rows = [e for e in skill.evaluations if e.task in (None, skill.task.name)]
            if not rows:
                return None
            newest = max(rows, key=lambda e: e.id)
            return newest.mean / newest.steps_per_episode

    def composition_scores(self) -> list[CompositionScore]:
        """Every stored evaluation of a composed skill (before any fine-tuning) on its own task's reward in that
        task's test arena: the evidence ``solve`` picks an operator by. A constituent's network stored as a
        skill of the compound (method 1 with a one-hot weight: solve's ``alone``) is no composition and is left
        out."""
        query = (select(TaskRow.name, TaskRow.spec, SkillRow.method, SkillRow.coefficients, EvaluationRow.task,
                        EvaluationRow.arena, EvaluationRow.mean, EvaluationRow.steps_per_episode)
                 .join(SkillRow, SkillRow.task_id == TaskRow.id)
                 .join(EvaluationRow, EvaluationRow.skill_id == SkillRow.id)
                 .where(SkillRow.origin == "composed"))
        with self.read() as s:
            return [CompositionScore(name, len(spec.get("constituents") or ()), method, mean / steps, spec["kind"],
                                     spec.get("and_reward", "mean"))
                    for name, spec, method, weights, task, arena, mean, steps in s.execute(query)
                    if task in (None, name) and arena == spec["test_arena"]["name"]
                    and not (weights and sum(w != 0 for w in weights) == 1)]

    def add_baseline(self, task: str, arena: str, per_trial: list[list[float]], seeds: list[int],
                     steps: int) -> None:
        """Keep the random policy's rewards on ``task`` (once per setting): a normalized score's zero."""
        with self.write() as s:
            repo.add_baseline(s, task, arena, per_trial, seeds, steps)

    def save_experiment(self, name: str, result: dict) -> None:
        """Keep an experiment's result (its ``--json``) under ``name``, replacing a former run's. A value that
        is not finite is kept as null: PostgreSQL's JSON holds no NaN."""
        with self.write() as s:
            repo.save_experiment(s, name, result["experiment"], _finite(result))

    def contents(self) -> LibraryContents:
        """Every task, skill, evaluation, baseline and experiment result, read in one session."""
        with self.read() as s:
            tasks, skills, baselines, experiments = repo.site(s)
            return LibraryContents(
                [TaskSpec.model_validate(t.spec) for t in tasks],
                {t.name: t.measured_kind for t in tasks if t.measured_kind},
                [skill_info(k) for k in skills],
                {k.id: [trial_means(e.per_trial) for e in k.evaluations] for k in skills},
                [baseline(b) for b in baselines], [stored_experiment(e) for e in experiments])

    # --- bundles --------------------------------------------------------------------------------------------

    def export_bundle(self, skill_ids: Sequence[int], path: str | Path) -> list[int]:
        """Write the skills, with their whole lineage, tasks and initial networks, to a bundle file (a zip of
        JSON and safetensors with a sha256 manifest; docs/cluster.md). Returns every skill id it holds."""
        if not skill_ids:
            raise InputError("name at least one skill to export")
        with self.read() as s:
            return skills_db.export_bundle(s, list(skill_ids), path)

    def import_bundle(self, path: str | Path) -> ImportedBundle:
        """Read a bundle in one transaction (a bundle that is refused leaves nothing behind): every part
        verified, ids mapped, lineage kept, tasks of the same name and definition reused (another definition is
        refused). Rewards are never imported as code: ``missing_rewards`` names those this process cannot
        resolve, which a plugin must register before those tasks are trained or evaluated. The content is
        checked first (lifelong.rooms.bundle_check): a bundle that fails is refused with the reason."""
        from lifelong.rooms.bundle_check import check_bundle

        check_bundle(path)
        for attempt in range(3):
            try:
                with self.write() as s:
                    done = skills_db.import_bundle(s, path)
                break
            except sqlalchemy.exc.IntegrityError as exc:  # another import stored one of its tasks meanwhile:
                if not _task_name_taken(exc):           # retry, and the task it stored is now reused
                    raise InputError(f"{path}: the knowledge base refused one of its records "
                                     f"({str(exc.orig).splitlines()[0]}); nothing was imported") from None
                if attempt == 2:
                    raise InputError(f"{path}: other imports kept storing the same tasks at the same time; "
                                     "import it again") from None
        missing = []
        for ref in done.rewards:
            try:
                resolve_reward(ref)
            except InputError:
                missing.append(ref)
        return ImportedBundle(done.skills, done.reused_skills, done.tasks_added, done.tasks_reused, missing)

    # --- views ----------------------------------------------------------------------------------------------

    def report(self) -> list[TaskView]:
        with self.read() as s:
            return task_views(repo.report(s))

    def skill_info(self, skill_id: int) -> SkillInfo:
        with self.read() as s:
            return skill_info(repo.get_skill(s, skill_id))

    def trained_steps(self, skill_id: int) -> int:
        """The robot-steps the run that made ``skill_id`` trained (0 for a composed skill): learners train whole
        rollouts, so not always its budget's episodes x steps (PPO on the Burger: 4,096 for 5,000)."""
        with self.read() as s:
            run = s.scalar(select(RunRow).where(RunRow.skill_id == skill_id))
            return 0 if run is None else int(run.steps)


LEASE_TTL = 60.0
"""Seconds after its last renewal at which a lease expires (its holder renews it every ``LEASE_TTL / 6``)."""


def _live(row: LeaseRow) -> bool:
    if time.time() - row.renewed_at > LEASE_TTL:
        return False
    return row.host != socket.gethostname() or holder_alive(row.pid, row.started)


def _mine(row: LeaseRow) -> bool:
    mine = me()
    return row.pid == mine["pid"] and row.host == mine["host"] and row.started in (None, mine["started"])


def _finite(value):
    """``value`` with every float that is not finite replaced by None (JSON as every database holds it)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _task_name_taken(exc: sqlalchemy.exc.IntegrityError) -> bool:
    """Whether the constraint that failed is the tasks' unique name (what a concurrent import of the same tasks
    trips), as SQLite and PostgreSQL name it."""
    text = str(exc.orig)
    return "tasks.name" in text or "tasks_name_key" in text


def _cannot_open(db: str | None, exc: BaseException) -> InputError:
    return InputError(f"cannot open the knowledge base {skills_db.shown_url(db)!r}: {str(exc).splitlines()[0]}; "
                      "give --db a writable path or a SQLAlchemy URL")


@contextmanager
def _translated() -> Iterator[None]:
    """Knowledge-base errors reach users as library errors: bad input for missing/conflicting names."""
    try:
        yield
    except (skills_db.NotFound, skills_db.Conflict) as exc:
        raise InputError(str(exc)) from None
    except skills_db.BundleError as exc:
        raise InputError(str(exc)) from None
    except skills_db.CorruptWeights as exc:
        raise LifelongError(str(exc)) from None
