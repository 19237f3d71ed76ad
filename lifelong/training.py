"""What the library trains: typed run requests, the jobs they become, and storing each result as it comes back.

Jobs are pure and run on any executor (:mod:`lifelong.scheduler`); this module is the coordinator's half, the
only one that writes, which is what keeps SQLite safe under parallel training.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, replace

from lifelong.agents.a2c import A2CConfig, Budget, ProgressCallback
from lifelong.errors import InputError, Interrupted, LifelongError, plural, positive_integer
from lifelong.representation import FULL
from lifelong.scheduler import JobOutcome, OnJob, TrainJob, run_jobs
from lifelong.store import Store
from lifelong.tasks import TaskSpec


@dataclass(frozen=True)
class TrainRun:
    """A training run from scratch stored under a stable tag (how experiments find their runs again)."""

    tag: str
    task: str
    representation: int = FULL
    scaffolded: bool = True
    seed: int = 0


@dataclass(frozen=True)
class FineTuning:
    """What a fine-tuning changes from its start's own hyperparameters (None keeps the start's, so
    ``FineTuning()`` fine-tunes with the settings the skill was trained with).

    Fewer robots per update turn the same robot-steps into more updates and longer runs per robot: at the
    paper scale, 4 robots at lr 0.005 fine-tune method 1's C1 and C3 skills better with 1-4 % of scratch's
    steps than the paper's 32 robots at lr 0.01, and as well with 10 % (docs/results.md, "Fewer robots, more
    updates"). :data:`FEW_ROBOTS` is that setting, and every fine-tuning's default."""

    robots: int | None = None
    learning_rate: float | None = None

    def __post_init__(self) -> None:
        if self.robots is not None:
            positive_integer("fine-tuning robots", self.robots)
        lr = self.learning_rate
        if lr is not None and (isinstance(lr, bool) or not isinstance(lr, numbers.Real) or not 0 < lr < math.inf):
            raise InputError(f"fine-tuning learning rate must be a finite number > 0, got {lr!r}")

    @property
    def changes(self) -> dict[str, int | float]:
        """The A2CConfig fields this fine-tuning replaces, with their values."""
        return {k: v for k, v in (("robots", self.robots), ("learning_rate", self.learning_rate)) if v is not None}

    def applied(self, config: A2CConfig) -> A2CConfig:
        """``config`` with this fine-tuning's changes."""
        return replace(config, **self.changes)

    @property
    def suffix(self) -> str:
        """What experiments append to a fine-tuning's run tag (``-robots4-lr0.005``; none for ``FineTuning()``,
        whose tags are the ones stored before fine-tunings had settings), so that runs of other settings are
        never reused for these."""
        short = {"robots": "robots", "learning_rate": "lr"}
        return "".join(f"-{short[k]}{v:g}" for k, v in self.changes.items())


FEW_ROBOTS = FineTuning(robots=4, learning_rate=0.005)
"""The default fine-tuning: 4 robots per update at lr 0.005, whatever the start was trained with."""


@dataclass(frozen=True)
class FineTuneRun:
    """Continue training a stored skill for ``budget`` in its task's training arena (``settings``: what the
    fine-tuning changes from the skill's own hyperparameters; ``FineTuning()`` changes nothing)."""

    skill: int
    budget: Budget
    seed: int = 0
    tag: str | None = None
    settings: FineTuning = FEW_ROBOTS


@dataclass(frozen=True)
class ComposeRun:
    """Compose ``task`` from one stored skill per constituent with the operator ``method``."""

    task: str
    skills: tuple[int, ...]
    method: str = "1"
    coefficients: Sequence[float] | None = None
    tag: str | None = None


class Trainer:
    """Turns run requests into jobs, runs them and stores what they return."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def job(self, spec: TaskSpec, representation: int, budget: Budget, seed: int, scaffolded: bool,
            config: A2CConfig, tag: str | None = None) -> TrainJob:
        """A job from the seed's initial networks, which the knowledge base records with the skill, in its
        transaction (task arithmetic and the shared-initialization check read them). A reward this process
        cannot resolve is refused here, as bad input, before anything runs."""
        spec.reward_function()
        return TrainJob(spec, representation, budget, seed, scaffolded, config, tag=tag)

    def fine_tune_job(self, run: FineTuneRun) -> TrainJob:
        start = self.store.starting_point(run.skill)
        start.task.reward_function()
        config = run.settings.applied(start.config)
        return TrainJob(start.task, start.representation, run.budget, run.seed, True, config,
                        init=start.weights, init_features=start.features, init_id=start.init_id, tag=run.tag)

    def run(self, jobs: Sequence[TrainJob], executor: str, workers: int | None, origin: str = "trained",
            lineage: Sequence[Sequence[tuple[int, str]]] | None = None, on_job: OnJob | None = None,
            on_episode: ProgressCallback | None = None) -> list[int]:
        """Run jobs and store each result as soon as it comes back (so an interrupted batch keeps what
        finished); ``lineage[i]`` are job i's parents. Returns the stored skill ids in job order."""
        stored: dict[int, int] = {}

        def store(index: int, outcome: JobOutcome) -> None:
            if outcome.result is not None:
                parents = lineage[index] if lineage else ()
                stored[index] = self.store.add_trained(outcome.job, outcome.result, origin, parents)
            if on_job is not None:
                on_job(index, outcome)

        outcomes = run_jobs(jobs, executor, workers, store, on_episode)
        ids = [stored[i] for i in sorted(stored)]
        stopped = [o.job.checkpoint for o in outcomes if o.interrupted]
        if stopped:
            left = [c for c in stopped if c]
            raise Interrupted(f"training interrupted; {plural(len(ids), 'finished run')} stored, "
                              f"{plural(len(left), 'checkpoint')} left", ", ".join(left))
        failures = [o.error for o in outcomes if o.error]
        if failures:
            kept = f" ({plural(len(ids), 'other run')} stored)" if ids else ""
            raise LifelongError(f"{len(failures)} of {plural(len(jobs), 'training job')} failed{kept}: "
                                + "; ".join(failures))
        return ids
