"""Training jobs and the executors that run them. Jobs are pure (spec in, weights and metrics out); only the
coordinator (:class:`lifelong.library.Library`) writes to the database, which keeps SQLite safe under
parallel training."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

from lifelong.agents.a2c import A2C, A2CConfig, Budget, TrainResult
from lifelong.errors import InputError, LifelongError
from lifelong.representation import features_for
from lifelong.tasks import TaskSpec

EXECUTORS = ("inline", "process")


@dataclass(frozen=True)
class TrainJob:
    """One training run, fully described by data (picklable)."""

    task: TaskSpec
    representation: int
    budget: Budget
    seed: int = 0
    scaffolded: bool = True
    config: A2CConfig = A2CConfig()
    init: tuple[dict, dict] | None = None
    """Starting (actor, critic) state dicts (fine-tuning); None: the seed's initial networks."""
    init_features: tuple[str, ...] | None = None
    init_id: int | None = None
    """The knowledge base's record of the initial networks, kept on the resulting skill."""
    tag: str | None = None
    """A stable name for the run (experiments look runs up by it to resume)."""

    @property
    def features(self) -> tuple[str, ...]:
        return self.init_features or features_for(self.representation, self.task.features)


def run_job(job: TrainJob) -> TrainResult:
    """Train one job in this process."""
    agent = A2C(job.task.reward_function(), job.task.arena(job.scaffolded), job.features, job.config, job.seed,
                init=job.init)
    return agent.learn(job.budget)


@dataclass(frozen=True)
class JobOutcome:
    job: TrainJob
    result: TrainResult | None
    error: str | None


def run_jobs(jobs: Sequence[TrainJob], executor: str = "process", workers: int | None = None) -> list[JobOutcome]:
    """Run training jobs; one failing job does not lose the others' results."""
    return parallel_map(_guarded, jobs, executor, workers)


T = TypeVar("T")
R = TypeVar("R")


def parallel_map(fn: Callable[[T], R], items: Sequence[T], executor: str = "process",
                 workers: int | None = None) -> list[R]:
    """``[fn(x) for x in items]`` inline or on a local process pool (one process per core by default)."""
    if executor not in EXECUTORS:
        raise InputError(f"unknown executor {executor!r}: choose one of {', '.join(EXECUTORS)} "
                         "(Ray is not supported yet)")
    if executor == "inline" or len(items) <= 1:
        return [fn(x) for x in items]
    workers = workers or min(len(items), multiprocessing.cpu_count())
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(fn, items))


def _guarded(job: TrainJob) -> JobOutcome:
    try:
        return JobOutcome(job, run_job(job), None)
    except LifelongError as exc:
        return JobOutcome(job, None, f"{job.task.name}: {exc}")
