"""Training jobs and the executors that run them. Jobs are pure (spec in, weights and metrics out); only the
coordinator (:class:`lifelong.library.Library`) writes to the database, which keeps SQLite safe under
parallel training."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import hashlib
import json
import multiprocessing
import os
import platform
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import nullcontext
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import TypeVar

import numpy as np

from lifelong.agents.config import A2CConfig, Budget, ProgressCallback, TrainResult
from lifelong.agents.learners import learner_for
from lifelong.agents.logger import run_logger
from lifelong.agents.networks import state_arrays
from lifelong.agents.on_policy import OnPolicy
from lifelong.errors import TRACEBACK_ENVIRONMENT, InputError, Interrupted, LifelongError, raised, seed_checked
from lifelong.representation import features_for
from lifelong.rooms.stop import STOP_REQUESTED, stops_itself
from lifelong.tasks import TaskSpec

EXECUTORS = ("inline", "process", "ray")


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
    checkpoint: str | None = None
    """Where Ctrl-C saves the run, and where a rerun of the same job resumes from."""
    log_dir: str | None = None
    """Training logs go to ``log_dir/<name>/`` (CSV, and TensorBoard events with the extra installed)."""

    def __post_init__(self) -> None:  # refused where the job is made, not in a worker after others started
        if not isinstance(self.budget, Budget):
            raise InputError(f"a budget must be a lifelong.Budget(episodes, steps), got {self.budget!r}")
        seed_checked(self.seed)
        features_for(self.representation, self.task.features, self.task.robot)  # an unknown representation raises

    @property
    def features(self) -> tuple[str, ...]:
        return self.init_features or features_for(self.representation, self.task.features, self.task.robot)

    @property
    def identity(self) -> str:
        """A digest of every setting that changes the run: the task's whole definition (its arenas and robot
        included), representation and features, budget, seed, scaffold, learner configuration, the networks it
        starts from, and this package's version. A checkpoint is resumed only by a run of the same identity."""
        digest = hashlib.sha256(json.dumps({
            "task": self.task.model_dump(mode="json"), "representation": self.representation,
            "features": list(self.features), "budget": [self.budget.episodes, self.budget.steps], "seed": self.seed,
            "scaffolded": self.scaffolded, "config": self.config.stored(), "version": _version()},
            sort_keys=True).encode())
        for net in self.init or ():
            for key in sorted(net):
                digest.update(key.encode())
                digest.update(np.ascontiguousarray(np.asarray(net[key], dtype=np.float32)).tobytes())
        return digest.hexdigest()[:16]

    @property
    def lease_key(self) -> str:
        """What one coordinator at a time may train: the run's identity, and its tag where it has one (two
        tagged runs of the same settings, as an experiment's two arms, are two runs)."""
        if self.tag is None:
            return self.identity
        return hashlib.sha256(f"{self.identity}\n{self.tag}".encode()).hexdigest()[:16]

    @property
    def name(self) -> str:
        """The run's settings as a readable name (its log folder; its checkpoint adds :attr:`identity`)."""
        where = "scaffold" if self.scaffolded else "test"
        return (f"{self.task.name}-rep{self.representation}-{where}-seed{self.seed}-{self.budget.episodes}x"
                f"{self.budget.steps}-n{self.config.n_steps}-g{self.config.gamma:g}")


@functools.cache
def _version() -> str:
    from importlib.metadata import version

    return version("lifelong")


_STOP = None
"""In a pool worker: the coordinator's shared stop flag (a one-byte shared value; 1 means stop)."""


def _die_with(coordinator: int) -> None:
    """A pool worker dies with its coordinator, on ``kill -9`` too: Linux's parent-death signal (``prctl``), and
    elsewhere a daemon thread that checks the parent every second. Without it an orphaned worker ran on, then
    hung holding its memory."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError):
        def watch() -> None:
            while os.getppid() == coordinator:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()
    if os.getppid() != coordinator:  # the coordinator died before the signal was armed
        os._exit(1)


PR_SET_PDEATHSIG = 1


def _worker_init(stop, coordinator: int) -> None:
    """Pool workers leave signals to the coordinator: SIGINT is ignored (a Ctrl-C at the terminal reaches every
    process, ``kill -INT`` only the coordinator, and either way the coordinator raises the stop flag), and
    SIGTERM, which a scheduler sends before preempting, raises the flag itself. Each run then checkpoints at its
    next update, whichever process the signal reached."""
    global _STOP
    _die_with(coordinator)
    _STOP = stop
    if stop is None:
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def request_stop(*_) -> None:
        stop.value = 1

    signal.signal(signal.SIGTERM, request_stop)


def _stop_requested() -> bool:
    return bool(_STOP.value) if _STOP is not None else STOP_REQUESTED.is_set()


def run_job(job: TrainJob, callback: ProgressCallback | None = None) -> TrainResult:
    """Train one job in this process (resuming from its checkpoint if one was left)."""
    learner = learner_for(job.config)  # the configuration names its learner: A2C, PPO, or a plugin's
    agent = learner(job.task.reward_function(), job.task.arena(job.scaffolded), job.features, job.config, job.seed,
                    init=job.init)
    logger = run_logger(Path(job.log_dir) / job.name) if job.log_dir else None
    stop = _stop_requested
    try:
        # the on-policy loop (A2C's, PPO's, a plugin's that keeps it) checks the stop flag at every update: no
        # signal need interrupt it; a learner with a learn of its own is interrupted as before
        checks_stop = isinstance(agent, OnPolicy) and type(agent).learn is OnPolicy.learn
        with stops_itself() if checks_stop else nullcontext():
            result = agent.learn(job.budget, callback=callback, checkpoint=job.checkpoint, logger=logger, stop=stop)
    finally:
        if logger is not None:
            logger.close()
    if job.checkpoint:
        done = Path(job.checkpoint)
        done.unlink(missing_ok=True)
        try:  # the last run to finish takes the folder with it: no empty checkpoint folder is left behind
            done.parent.rmdir()
        except OSError:
            pass  # other runs' checkpoints are still there, or it was never made
    return result._replace(machine=_machine())


def _machine() -> str:
    """This host, and the Ray node's id when the job runs on a Ray cluster (stored with the run)."""
    host = platform.node()
    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        return f"{host} ray-node {ray.get_runtime_context().get_node_id()[:16]}"
    return host


@dataclass(frozen=True)
class JobOutcome:
    job: TrainJob
    result: TrainResult | None
    error: str | None
    interrupted: bool = False


OnJob = Callable[[int, "JobOutcome"], None]
"""Called in the coordinator as each job ends, with its index and outcome."""


def run_jobs(jobs: Sequence[TrainJob], executor: str = "process", workers: int | None = None,
             on_job: OnJob | None = None, on_episode: ProgressCallback | None = None) -> list[JobOutcome]:
    """Run training jobs; one failing job does not lose the others' results. ``on_episode`` reports every
    episode of inline jobs (a process pool reports per finished job through ``on_job``)."""
    if executor != "inline":  # a fine-tuning job's start goes to its worker as numpy (networks.state_arrays)
        jobs = [j if j.init is None else replace(j, init=(state_arrays(j.init[0]), state_arrays(j.init[1])))
                for j in jobs]
    if executor == "inline" and on_episode is not None:
        return parallel_map(partial(_guarded, callback=on_episode), jobs, "inline", workers, on_job)
    return parallel_map(_guarded, jobs, executor, workers, on_job, stoppable=True, lost=_lost, died=_died)


T = TypeVar("T")
R = TypeVar("R")


def parallel_map(fn: Callable[[T], R], items: Sequence[T], executor: str = "process",
                 workers: int | None = None, on_result: Callable[[int, R], None] | None = None,
                 stoppable: bool = False, lost: Callable[[T, Exception], R] | None = None,
                 died: Callable[[T], R] | None = None) -> list[R]:
    """``[fn(x) for x in items]`` inline or on a local process pool (one process per core by default);
    ``on_result(index, result)`` is called in this process as each one finishes.

    On a pool, a KeyboardInterrupt in this process (Ctrl-C, ``kill -INT``, or SIGTERM where the CLI turns it
    into one) cancels what has not started. With ``stoppable`` (training jobs, which check the stop flag at
    every update and checkpoint), it raises the workers' stop flag and collects every job's outcome first.
    On Ray, ``lost(item, error)`` stands in for the result of an item whose task Ray gave up on (its node died
    more often than Ray retries); without it the error is raised. On a pool, ``died(item)`` stands in for each
    item whose result a dead worker process took with it (killed, or out of memory: the pool then stops the
    other workers, which checkpoint as on Ctrl-C), called once every worker has exited."""
    if executor not in EXECUTORS:
        raise InputError(f"unknown executor {executor!r}: choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise InputError(f"workers must be at least 1 (or None: one per core), got {workers}")
    results: list = [None] * len(items)
    if executor == "ray":
        return _ray_map(fn, items, workers, on_result, lost)
    if executor == "inline" or len(items) <= 1:
        for i, x in enumerate(items):
            results[i] = fn(x)
            if on_result:
                on_result(i, results[i])
        return results
    workers = workers or min(len(items), multiprocessing.cpu_count())
    context = multiprocessing.get_context("fork")
    stop = context.RawValue("b", 0)
    init = {"initializer": _worker_init, "initargs": (stop if stoppable else None, os.getpid())}
    with ProcessPoolExecutor(workers, mp_context=context, **init) as pool:
        futures = {pool.submit(fn, x): i for i, x in enumerate(items)}
        pending = set(futures)

        broken: list[int] = []

        def collect(future) -> None:
            pending.discard(future)
            i = futures[future]
            try:
                results[i] = future.result()
            except BrokenProcessPool:
                if died is None:
                    raise
                broken.append(i)
                return
            if on_result:
                on_result(i, results[i])

        try:
            for future in as_completed(futures):
                collect(future)
        except KeyboardInterrupt:
            if not stoppable:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            stop.value = 1  # every running job checkpoints at its next update; queued ones stop before starting
            for future in as_completed(list(pending)):
                collect(future)
    for i in broken:  # after the pool's exit: the workers it stopped have written their checkpoints by now
        results[i] = died(items[i])
        if on_result:
            on_result(i, results[i])
    return results


def _ray_map(fn: Callable[[T], R], items: Sequence[T], workers: int | None,
             on_result: Callable[[int, R], None] | None, lost: Callable[[T, Exception], R] | None = None) -> list[R]:
    """The same map on a Ray cluster: ``$RAY_ADDRESS`` if set, else a local Ray started with ``workers`` CPUs.
    Jobs are pure, so nothing but their results comes back; the coordinator still does every write."""
    try:
        import ray
    except ImportError:
        raise InputError("the ray executor needs Ray: pip install 'lifelong[ray]'") from None
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        # without RAY_ADDRESS, always a new local instance: "local" keeps Ray from joining whatever cluster it
        # last saw on this machine
        ray.init(address=address or "local", num_cpus=None if address else workers,
                 include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1)(_apply)  # Ray retries a task whose node dies (3 times by default)
    pending = {task.remote(fn, x): i for i, x in enumerate(items)}
    results: list = [None] * len(items)
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        i = pending.pop(done[0])
        try:
            results[i] = ray.get(done[0])
        except (ray.exceptions.RayTaskError, ray.exceptions.RayError) as exc:
            if lost is None:
                raise
            results[i] = lost(items[i], exc)
        if on_result:
            on_result(i, results[i])
    return results


def _apply(fn: Callable[[T], R], x: T) -> R:
    return fn(x)


def _lost(job: TrainJob, error: Exception) -> JobOutcome:
    return JobOutcome(job, None, f"{job.task.name} seed {job.seed}: lost on the Ray cluster ({type(error).__name__}: "
                                 f"{str(error).splitlines()[0][:200]}); run the command again to train it")


def _died(job: TrainJob) -> JobOutcome:
    """A job whose pool worker process died, or that the pool stopped when another one did."""
    if job.checkpoint and Path(job.checkpoint).exists():
        return JobOutcome(job, None, f"{job.task.name} seed {job.seed}: stopped when a worker died",
                          interrupted=True)
    return JobOutcome(job, None, f"{job.task.name} seed {job.seed}: its worker process died (killed, or out of "
                                 "memory) before it finished")


def _guarded(job: TrainJob, callback: ProgressCallback | None = None) -> JobOutcome:
    if _stop_requested():  # stopped before it started: it has nothing to checkpoint
        return JobOutcome(replace(job, checkpoint=None), None, f"{job.task.name}: not started", interrupted=True)
    try:
        return JobOutcome(job, run_job(job, callback), None)
    except Interrupted as exc:
        return JobOutcome(job, None, f"{job.task.name}: {exc}", interrupted=True)
    except LifelongError as exc:
        return JobOutcome(job, None, f"{job.task.name}: {exc}")
    except Exception as exc:  # user code (a plugin's reward or sensor) raised: this job fails, the others go on
        if os.environ.get(TRACEBACK_ENVIRONMENT):
            raise
        return JobOutcome(job, None, f"{job.task.name}: {raised(exc)}; no weights were kept")
