"""SQLAlchemy 2 ORM models of the knowledge base: tasks, skills with lineage, training runs, evaluations."""

from __future__ import annotations

from datetime import UTC, datetime

from sqlalchemy import JSON, BigInteger, ForeignKey, LargeBinary, String, UniqueConstraint
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def _now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    pass


class TaskRow(Base):
    """A task definition, self-contained: its full spec (arenas included) is stored as JSON."""

    __tablename__ = "tasks"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(64), unique=True)
    kind: Mapped[str] = mapped_column(String(16))
    description: Mapped[str] = mapped_column(default="")
    reward: Mapped[str | None]
    features: Mapped[list] = mapped_column(JSON)
    scaffold_arena: Mapped[dict] = mapped_column(JSON)
    test_arena: Mapped[dict] = mapped_column(JSON)
    spec: Mapped[dict] = mapped_column(JSON)
    measured_kind: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    """A compound's kind as ``lifelong diagnose`` last measured it (lifelong.measure.compound_kinds.CompoundKind),
    or None."""
    created_at: Mapped[datetime] = mapped_column(default=_now)
    constituents: Mapped[list[TaskRow]] = relationship(
        secondary="task_constituents", primaryjoin="TaskRow.id == TaskConstituent.task_id",
        secondaryjoin="TaskRow.id == TaskConstituent.constituent_id", order_by="TaskRow.name", viewonly=True)
    skills: Mapped[list[SkillRow]] = relationship(back_populates="task", order_by="SkillRow.version")


class TaskConstituent(Base):
    __tablename__ = "task_constituents"
    task_id: Mapped[int] = mapped_column(ForeignKey("tasks.id", ondelete="CASCADE"), primary_key=True)
    constituent_id: Mapped[int] = mapped_column(ForeignKey("tasks.id", ondelete="RESTRICT"), primary_key=True)


class InitRow(Base):
    """A stored initial network: skills trained from the same one can be merged by task arithmetic, and
    averaging skills that do not share one is warned about."""

    __tablename__ = "initializations"
    id: Mapped[int] = mapped_column(primary_key=True)
    features: Mapped[list] = mapped_column(JSON)
    architecture: Mapped[dict] = mapped_column(JSON)
    seed: Mapped[int]
    actor_weights: Mapped[bytes] = mapped_column(LargeBinary)
    critic_weights: Mapped[bytes] = mapped_column(LargeBinary)
    sha256: Mapped[str] = mapped_column(String(64), unique=True)
    """Of the actor and critic blobs together: one row per distinct initial network."""
    created_at: Mapped[datetime] = mapped_column(default=_now)


class SkillRow(Base):
    """Trained, composed or fine-tuned actor and critic weights for one task (safetensors + sha256)."""

    __tablename__ = "skills"
    __table_args__ = (UniqueConstraint("task_id", "version"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    task_id: Mapped[int] = mapped_column(ForeignKey("tasks.id", ondelete="RESTRICT"))
    version: Mapped[int]
    origin: Mapped[str] = mapped_column(String(16))
    method: Mapped[str | None] = mapped_column(String(32))
    coefficients: Mapped[list | None] = mapped_column(JSON)
    fidelity: Mapped[float | None] = mapped_column(nullable=True)
    """A distilled composition's share of states whose most likely action it keeps; None for the others."""
    representation: Mapped[int]
    features: Mapped[list] = mapped_column(JSON)
    architecture: Mapped[dict] = mapped_column(JSON)
    hyperparameters: Mapped[dict] = mapped_column(JSON)
    seed: Mapped[int | None]
    arena: Mapped[str] = mapped_column(String(128))
    actor_weights: Mapped[bytes] = mapped_column(LargeBinary)
    actor_sha256: Mapped[str] = mapped_column(String(64))
    critic_weights: Mapped[bytes] = mapped_column(LargeBinary)
    critic_sha256: Mapped[str] = mapped_column(String(64))
    init_id: Mapped[int | None] = mapped_column(ForeignKey("initializations.id", ondelete="RESTRICT"))
    tag: Mapped[str | None] = mapped_column(String(200), index=True)
    """Stable run name given by an experiment, so an interrupted one resumes where it stopped."""
    status: Mapped[str] = mapped_column(String(16), default="ready")
    created_at: Mapped[datetime] = mapped_column(default=_now)
    task: Mapped[TaskRow] = relationship(back_populates="skills")
    init: Mapped[InitRow | None] = relationship()
    parents: Mapped[list[SkillParent]] = relationship(foreign_keys="SkillParent.skill_id",
                                                      cascade="all, delete-orphan", order_by="SkillParent.position")
    run: Mapped[RunRow | None] = relationship(back_populates="skill", cascade="all, delete-orphan")
    evaluations: Mapped[list[EvaluationRow]] = relationship(back_populates="skill", order_by="EvaluationRow.id")


class SkillParent(Base):
    """Lineage: a composed skill's exact constituent versions, or a fine-tuned skill's starting skill."""

    __tablename__ = "skill_parents"
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), primary_key=True)
    parent_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="RESTRICT"), primary_key=True)
    role: Mapped[str] = mapped_column(String(16))
    position: Mapped[int] = mapped_column(default=0)
    parent: Mapped[SkillRow] = relationship(foreign_keys=[parent_id])


class RunRow(Base):
    """The training run that produced a skill."""

    __tablename__ = "runs"
    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), unique=True)
    episodes: Mapped[int]
    steps_per_episode: Mapped[int]
    episode_rewards: Mapped[list] = mapped_column(JSON)
    steps: Mapped[int]
    wall_time: Mapped[float]
    package_version: Mapped[str] = mapped_column(String(32))
    machine: Mapped[str] = mapped_column(String(128))
    skill: Mapped[SkillRow] = relationship(back_populates="run")


class EvaluationRow(Base):
    """N trials x E episodes of a skill in an arena: every per-episode reward, with the seeds used."""

    __tablename__ = "evaluations"
    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), index=True)
    task: Mapped[str | None] = mapped_column(String(64))
    """The task whose reward was measured (a skill can be scored on a compound it is part of)."""
    arena: Mapped[str] = mapped_column(String(128))
    trials: Mapped[int]
    episodes: Mapped[int]
    steps_per_episode: Mapped[int]
    per_trial: Mapped[list] = mapped_column(JSON)
    mean: Mapped[float]
    std: Mapped[float]
    seeds: Mapped[list] = mapped_column(JSON)
    draws: Mapped[str | None] = mapped_column(String(32))
    """How the evaluator drew actions (its own label); empty for rows stored before it said."""
    purpose: Mapped[str | None] = mapped_column(String(16))
    """"test" (an evaluation, an experiment's test phase) or "check" (solve checking a start against its
    target); empty for rows stored before it was kept."""
    created_at: Mapped[datetime] = mapped_column(default=_now)
    skill: Mapped[SkillRow] = relationship(back_populates="evaluations")


class LeaseRow(Base):
    """A coordinator's claim on a run it is training (the run's identity), renewed while it trains: another
    coordinator of the same run waits for its result. A lease not renewed for ``LEASE_TTL`` seconds, or whose
    holder is gone from this host, has expired."""

    __tablename__ = "leases"
    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    host: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int]
    started: Mapped[int | None] = mapped_column(BigInteger, nullable=True)
    """When the holder's process started (clock ticks since its host booted): a pid reused by another process
    after the holder died is not taken for the holder."""
    taken_at: Mapped[float | None] = mapped_column(nullable=True)
    renewed_at: Mapped[float]


class BaselineRow(Base):
    """The uniform random policy tested on a task's reward (``lifelong evaluate TASK --random``): what a skill's
    normalized score (x − random) / (scratch − random) needs beside the scratch skill, on the same seeds."""

    __tablename__ = "baselines"
    id: Mapped[int] = mapped_column(primary_key=True)
    task: Mapped[str] = mapped_column(String(64), index=True)
    arena: Mapped[str] = mapped_column(String(128))
    trials: Mapped[int]
    episodes: Mapped[int]
    steps_per_episode: Mapped[int]
    per_trial: Mapped[list] = mapped_column(JSON)
    mean: Mapped[float]
    std: Mapped[float]
    seeds: Mapped[list] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=_now)


class ExperimentRow(Base):
    """An experiment's result (what its ``--json`` prints), kept under a name that says which one it was
    (``table3-quick``, ``stream-paper-quick-every5000``): a rerun of the same one replaces it."""

    __tablename__ = "experiment_results"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    experiment: Mapped[str] = mapped_column(String(32))
    result: Mapped[dict] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=_now)
