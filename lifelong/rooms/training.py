"""What the library trains: typed run requests, the jobs they become, and storing each result as it comes back.

Jobs are pure and run on any executor (:mod:`lifelong.rooms.scheduler`); this module is the coordinator's half, the
only one that writes, which is what keeps SQLite safe under parallel training.
"""

from __future__ import annotations

import math
import numbers
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from lifelong.agents.config import A2CConfig, Budget, ProgressCallback
from lifelong.agents.learners import robot_defaults
from lifelong.errors import InputError, Interrupted, LifelongError, plural, positive_integer
from lifelong.paths import output_folder
from lifelong.representation import FULL
from lifelong.rooms import checkpoints
from lifelong.rooms.catalog import Catalog
from lifelong.rooms.scheduler import JobOutcome, OnJob, TrainJob, run_jobs
from lifelong.rooms.store import Store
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
"""The e-puck's default fine-tuning: 4 robots per update at lr 0.005, whatever the start was trained with."""


def default_fine_tuning(robot: str) -> FineTuning:
    """How a skill of ``robot`` is fine-tuned unless told otherwise: :data:`FEW_ROBOTS` on the e-puck (measured
    for its A2C skills); another robot's skills with their own settings (PPO's lr of 3e-4: 0.005 would undo a
    Gaussian skill)."""
    from lifelong.profiles import profile

    own = profile(robot).fine_tuning
    return FineTuning(robots=own.robots, learning_rate=own.learning_rate)


@dataclass(frozen=True)
class FineTuneRun:
    """Continue training a stored skill for ``budget`` in its task's training arena (``settings``: what the
    fine-tuning changes from the skill's own hyperparameters; ``FineTuning()`` changes nothing)."""

    skill: int
    budget: Budget
    seed: int = 0
    tag: str | None = None
    settings: FineTuning | None = None
    """None: the skill's robot's default (:func:`default_fine_tuning`)."""


@dataclass(frozen=True)
class ComposeRun:
    """Compose ``task`` from one stored skill per constituent with the operator ``method``."""

    task: str
    skills: tuple[int, ...]
    method: str = "1"
    coefficients: Sequence[float] | None = None
    tag: str | None = None


LEASE_POLL_S = 1.0
"""How often a coordinator waiting for another's run looks whether it is stored."""


def _renewing(store: Store, keys: Sequence[str]) -> threading.Event:
    """Renew ``keys``' leases every ``LEASE_TTL / 6`` seconds until the returned event is set."""
    from lifelong.rooms.store import LEASE_TTL

    done = threading.Event()

    def renew() -> None:
        while not done.wait(LEASE_TTL / 6):
            try:
                store.renew_leases(keys)
            except Exception:  # a busy database now and then: the next renewal comes well before expiry
                pass

    if keys:
        threading.Thread(target=renew, daemon=True).start()
    return done


@dataclass(frozen=True)
class TrainPlan:
    """What ``Trainer.train`` with given arguments does with each of its runs, known before it runs (so that a
    command can say it truly)."""

    same: list[int | None]
    """Per run, a stored skill trained with exactly its settings (``reuse`` returns it instead)."""
    finished: dict[int, int]
    """Runs that an interrupted call of this very batch had finished: run index -> the skill it returns again."""
    checkpointed: list[int]
    """Runs that resume from a checkpoint an interrupted call left."""

    def reused(self, reuse: bool) -> dict[int, int]:
        """Run index -> the stored skill returned for it rather than trained."""
        same = {i: k for i, k in enumerate(self.same) if k is not None} if reuse else {}
        return same | self.finished


class Trainer:
    """Turns run requests into jobs, runs them and stores what they return."""

    def __init__(self, store: Store, catalog: Catalog) -> None:
        self.store, self.catalog = store, catalog
        self.wait = True
        """Whether a run that another live coordinator is training is waited for (its result then reused);
        False gives up at once, with an error naming that coordinator (``--no-wait``)."""

    def train(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
              scaffolded: bool = True, config: A2CConfig | None = None, trials: int = 1,
              executor: str = "process", workers: int | None = None, checkpoint_dir: str | Path | None = None,
              on_job: OnJob | None = None, on_episode: ProgressCallback | None = None,
              arena: str | None = None, log_dir: str | Path | None = None, reuse: bool = False) -> list[int]:
        """Train ``trials`` skills for ``task`` from scratch (seeds ``seed``, ``seed + 1``...); returns skill ids.

        With ``checkpoint_dir``, Ctrl-C leaves one checkpoint per unfinished run there and raises
        :class:`Interrupted`; calling ``train`` again with the same arguments resumes them. ``arena`` (a
        built-in name or .toml path) replaces the task's scaffolded arena for these runs. With ``log_dir``,
        each run logs its losses, entropy, explained variance, episode rewards and throughput to
        ``log_dir/<run name>/`` (:mod:`lifelong.agents.logger`). With ``reuse``, a seed already trained with
        exactly these settings is not trained again: its stored skill is returned instead. ``config`` None: the
        task's robot's default (:func:`~lifelong.agents.learners.robot_defaults`).
        """
        every = self._jobs(task, representation, budget, seed, scaffolded, config, trials, arena)
        done = {i: self.store.same_run(j) for i, j in enumerate(every)} if reuse else {}
        done = {i: skill for i, skill in done.items() if skill is not None}
        record = None
        if checkpoint_dir is not None:  # what an interrupted run of this very batch had stored comes back
            record = checkpoints.batch_record(checkpoint_dir, [j.identity for j in every])
            finished = checkpoints.read_finished(record)
            done |= {i: finished[j.identity] for i, j in enumerate(every)
                     if j.identity in finished and self.store.skill_exists(finished[j.identity])}
        jobs = [j for i, j in enumerate(every) if i not in done]
        locks = []
        if checkpoint_dir is not None:  # made only when a run checkpoints, and removed once it is empty again
            jobs, locks = self._claimed(jobs, Path(checkpoint_dir))
        if log_dir is not None:
            jobs = [replace(j, log_dir=str(output_folder(log_dir, "training logs"))) for j in jobs]
        stored: dict[int, int] = {}

        def recorded(index: int, outcome: JobOutcome) -> None:
            """Each run into the batch's record as it is stored, so that a kill -9 (which runs no handler) still
            leaves the same command what it had finished."""
            if record is not None and index in stored:
                checkpoints.write_finished(record, {every[i].identity: k for i, k in done.items()}
                                           | {jobs[i].identity: k for i, k in stored.items()})
            if on_job is not None:
                on_job(index, outcome)

        try:
            trained = iter(self.run(jobs, executor, workers, on_job=recorded, on_episode=on_episode, stored=stored)
                           if jobs else [])
        except LifelongError as exc:  # interrupted, or a run failed (its worker died): the rerun takes up from here
            if record is not None and (isinstance(exc, Interrupted) or stored):
                checkpoints.write_finished(record, {every[i].identity: k for i, k in done.items()}
                                           | {jobs[i].identity: k for i, k in stored.items()})
            raise
        finally:
            for lock in locks:
                lock.release()
        if record is not None:
            checkpoints.forget(record)
        return [done[i] if i in done else next(trained) for i in range(trials)]

    @staticmethod
    def _claimed(jobs: Sequence[TrainJob], folder: Path) -> tuple[list[TrainJob], list[checkpoints.Lock]]:
        """Each job with its checkpoint (named by its settings and identity) where this coordinator holds the
        checkpoint's lock; a job whose checkpoint another live coordinator holds goes without one (its lease
        then makes this coordinator wait for that one's result)."""
        out, locks = [], []
        for job in jobs:
            path = folder / f"{job.name}-{job.identity}.safetensors"
            lock = checkpoints.Lock(path)
            if lock.acquire():
                out.append(replace(job, checkpoint=str(path)))
                locks.append(lock)
                continue
            holder = lock.holder or {}
            warnings.warn(f"{job.name}: another coordinator (pid {holder.get('pid', '?')} on "
                          f"{holder.get('host', '?')}) holds this run's checkpoint; this one waits for its result, "
                          "and trains the run without a checkpoint only if that one stops without a result",
                          stacklevel=3)
            out.append(job)
        return out, locks

    def plan(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
             scaffolded: bool = True, config: A2CConfig | None = None, trials: int = 1, arena: str | None = None,
             checkpoint_dir: str | Path | None = None) -> TrainPlan:
        """What :meth:`train` with these arguments will store, return and resume, found without storing."""
        every = self._jobs(task, representation, budget, seed, scaffolded, config, trials, arena, False)
        finished: dict[int, int] = {}
        checkpointed = []
        if checkpoint_dir is not None:
            done = checkpoints.read_finished(checkpoints.batch_record(checkpoint_dir, [j.identity for j in every]))
            finished = {i: done[j.identity] for i, j in enumerate(every)
                        if j.identity in done and self.store.skill_exists(done[j.identity])}
            checkpointed = [i for i, j in enumerate(every) if i not in finished
                            and (Path(checkpoint_dir) / f"{j.name}-{j.identity}.safetensors").exists()]
        return TrainPlan([self.store.same_run(j) for j in every], finished, checkpointed)

    def same_runs(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
                  scaffolded: bool = True, config: A2CConfig | None = None, trials: int = 1,
                  arena: str | None = None) -> list[int | None]:
        """For each run ``train`` would start, the stored skill already trained with exactly its settings."""
        return [self.store.same_run(j)
                for j in self._jobs(task, representation, budget, seed, scaffolded, config, trials, arena, False)]

    def _jobs(self, task: str, representation: int, budget: Budget, seed: int, scaffolded: bool,
              config: A2CConfig | None, trials: int, arena: str | None, record: bool = True) -> list[TrainJob]:
        """The runs of ``train``: seeds ``seed`` ... ``seed + trials - 1``, in ``arena`` if given. ``record``
        stores their initial networks (a job to run needs them; a lookup does not)."""
        spec = self.catalog.task(task)
        config = config or robot_defaults(spec.robot)
        where = None if arena is None else spec.resolve_arena(arena)
        if where is not None and where.robot_spec.name != spec.robot:
            raise InputError(f"{task} is a task of the {spec.robot} and the arena {where.name} is one of the "
                             f"{where.robot_spec.name}'s: train it in an arena of its own robot")
        if record:
            self.catalog.stored(spec)
        if where is not None:
            from lifelong.arenas import arena_to_dict

            spec = spec.model_copy(update={"scaffold_arena": arena_to_dict(where)})
            scaffolded = True
        if not record:
            return [TrainJob(spec, representation, budget, seed + i, scaffolded, config) for i in range(trials)]
        return [self.job(spec, representation, budget, seed + i, scaffolded, config) for i in range(trials)]

    def train_many(self, tasks: Sequence[str], budget: Budget = Budget(20, 5000), representation: int = FULL,
                   seed: int = 0, executor: str = "process", workers: int | None = None,
                   config: A2CConfig | None = None, reuse_after: int | None = None) -> list[int]:
        """Train one skill for each task, in parallel; returns the skill ids. With one seed and representation
        #1 they all start from one stored initial network (what task arithmetic needs). ``config`` None: each
        task's robot's default. ``reuse_after`` (the newest skill id when the caller found these missing): a run
        of the same settings another coordinator stored since is returned instead of trained again."""
        specs = [self.catalog.stored(self.catalog.task(t)) for t in tasks]
        jobs = [self.job(spec, representation, budget, seed, True, config or robot_defaults(spec.robot))
                for spec in specs]
        return self.run(jobs, executor, workers, reuse_after=reuse_after)

    def train_tagged(self, runs: Sequence[TrainRun], budget: Budget, executor: str = "process",
                     workers: int | None = None, config: A2CConfig = A2CConfig()) -> dict[str, int]:
        """Train each run whose tag is not stored yet, in parallel; returns tag -> skill id for all of them.
        What makes experiments resumable.

        A stored run is reused only if it was trained with the same budget and ``config``; otherwise this
        refuses (mixing hyperparameters in one table would be silent nonsense)."""
        todo = []
        for run in runs:
            skill_id = self.store.skill_id_by_tag(run.tag)
            if skill_id is None:
                todo.append(run)
                continue
            stored, trained = self.store.trained_with(skill_id)
            if stored != config.stored() or trained != budget:
                raise InputError(f"run {run.tag!r} is stored (skill {skill_id}) with other settings "
                                 f"({trained.episodes} x {trained.steps} steps, {stored}); use a fresh --db for "
                                 "this one")
        if todo:
            jobs = [self.job(self.catalog.stored(self.catalog.task(r.task)), r.representation, budget, r.seed,
                                      r.scaffolded, config, r.tag) for r in todo]
            self.run(jobs, executor, workers)
        return {r.tag: self.store.skill_id_by_tag(r.tag) for r in runs}

    def missing_primitives(self, task: str, representation: int) -> list[str]:
        """Constituents of ``task`` with no trained skill of ``representation``."""
        return [c for c in self.catalog.task(task).constituent_names
                if self.store.latest_skill_id(c, origin="trained", representation=representation) is None]

    def fine_tune(self, skill_id: int, budget: Budget, seed: int = 0, tag: str | None = None,
                  settings: FineTuning | None = None) -> int:
        """Continue training a (composed) skill in its task's training arena; the result's parent is it.
        ``settings`` sets its robots and learning rate (default: the robot's, ``lifelong.FEW_ROBOTS`` on the
        e-puck, 4 robots at lr 0.005; ``FineTuning()`` keeps the skill's own)."""
        return self.fine_tune_many([FineTuneRun(skill_id, budget, seed, tag, settings)], "inline")[0]

    def fine_tune_many(self, runs: Sequence[FineTuneRun], executor: str = "process",
                       workers: int | None = None) -> list[int]:
        """Fine-tune several skills in parallel; returns the new skill ids in the order of ``runs``."""
        jobs = [self.fine_tune_job(r) for r in runs]
        return self.run(jobs, executor, workers, "fine-tuned", [[(r.skill, "fine-tuned-from")] for r in runs])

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
        settings = run.settings if run.settings is not None else default_fine_tuning(start.task.robot)
        config = settings.applied(start.config)
        return TrainJob(start.task, start.representation, run.budget, run.seed, True, config,
                        init=start.weights, init_features=start.features, init_id=start.init_id, tag=run.tag)

    def run(self, jobs: Sequence[TrainJob], executor: str, workers: int | None, origin: str = "trained",
            lineage: Sequence[Sequence[tuple[int, str]]] | None = None, on_job: OnJob | None = None,
            on_episode: ProgressCallback | None = None, stored: dict[int, int] | None = None,
            reuse_after: int | None = None) -> list[int]:
        """Run jobs and store each result as soon as it comes back (so an interrupted batch keeps what
        finished); ``lineage[i]`` are job i's parents. Returns the stored skill ids in job order; ``stored``,
        where given, is filled with job index -> skill id as they are stored (an interrupted batch's too).

        A run from scratch is trained by one coordinator at a time: this one takes a lease on the run's identity
        in the knowledge base for the whole batch, and a run whose lease another live coordinator holds is not
        trained here; its result is waited for and reused (trained here after all if that coordinator stops
        without one). So two commands of the same runs at once train them once; one started after the other
        has finished trains its own (``--reuse`` returns the stored ones instead). With
        ``reuse_after`` (a skill id: runs that fill a gap found then, as ``compose --train-missing``), a run of
        the same settings stored since that skill, by another coordinator, is reused too."""
        stored = {} if stored is None else stored
        if origin != "trained" or lineage or any(j.init is not None for j in jobs):
            return self._run_now(jobs, executor, workers, origin, lineage, on_job, on_episode, stored)
        mark = self.store.last_skill_id() if reuse_after is None else reuse_after
        mine, theirs = [], []
        for i, job in enumerate(jobs):
            (mine if self.store.take_lease(job.lease_key) else theirs).append(i)
        for i in list(mine) if reuse_after is not None else ():
            found = self._stored_run(jobs[i])
            if found is not None and found > reuse_after:  # stored by another coordinator since the gap was found
                stored[i] = found
                mine.remove(i)
                self.store.release_leases([jobs[i].lease_key])
        keys = [jobs[i].lease_key for i in mine]
        renewing = _renewing(self.store, keys)
        try:
            done: dict[int, int] = {}

            def mine_done(index: int, outcome: JobOutcome) -> None:
                if index in done:
                    stored[mine[index]] = done[index]
                if on_job is not None:
                    on_job(mine[index], outcome)

            try:
                if mine:
                    self._run_now([jobs[i] for i in mine], executor, workers, origin, None, mine_done, on_episode,
                                  done)
            finally:
                stored.update({mine[k]: v for k, v in done.items()})
        finally:
            renewing.set()
            self.store.release_leases(keys)
        for i in theirs:
            stored[i] = self._awaited(jobs[i], executor, workers, on_episode, mark)
        return [stored[i] for i in range(len(jobs))]

    def _awaited(self, job: TrainJob, executor: str, workers: int | None, on_episode: ProgressCallback | None,
                 mark: int) -> int:
        """The skill another coordinator is training for ``job``, once it is stored; trained here if that
        coordinator's lease ends with no run of these settings stored."""
        holder = self.store.lease_holder(job.lease_key)
        if holder is not None and not self.wait:
            raise LifelongError(f"{job.task.name} seed {job.seed} is being trained by {holder}; not waiting for it "
                                "(--no-wait): rerun once it is stored, or without --no-wait to reuse its result")
        if holder is not None:
            warnings.warn(f"{job.task.name} seed {job.seed}: waiting for {holder}'s run of it, to reuse its result "
                          "(--no-wait gives up instead)", stacklevel=2)
        while self.store.lease_held(job.lease_key):
            time.sleep(LEASE_POLL_S)
        found = self._stored_run(job)  # the holder's result (or, had it stopped without one, an older equal run)
        if found is not None:
            return found
        return self.run([job], executor, workers, on_episode=on_episode, reuse_after=mark)[0]

    def _stored_run(self, job: TrainJob) -> int | None:
        """The newest stored skill of ``job``: by its tag where it has one, else by its settings."""
        return self.store.skill_id_by_tag(job.tag) if job.tag is not None else self.store.same_run(job)

    def _run_now(self, jobs: Sequence[TrainJob], executor: str, workers: int | None, origin: str,
                 lineage: Sequence[Sequence[tuple[int, str]]] | None, on_job: OnJob | None,
                 on_episode: ProgressCallback | None, stored: dict[int, int]) -> list[int]:
        """:meth:`run`'s work, without leases."""

        def store(index: int, outcome: JobOutcome) -> None:
            if outcome.result is not None:
                parents = lineage[index] if lineage else ()
                stored[index] = self.store.add_trained(outcome.job, outcome.result, origin, parents)
            if on_job is not None:
                on_job(index, outcome)

        outcomes = run_jobs(jobs, executor, workers, store, on_episode)
        ids = [stored[i] for i in sorted(stored)]
        stopped = [o.job.checkpoint for o in outcomes if o.interrupted]
        failures = [o.error for o in outcomes if o.error and not o.interrupted]
        left = [c for c in stopped if c]
        if stopped and not failures:
            raise Interrupted(f"training interrupted; {plural(len(ids), 'finished run')} stored, "
                              f"{plural(len(left), 'checkpoint')} left", ", ".join(left))
        if failures:
            kept = f" ({plural(len(ids), 'other run')} stored)" if ids else ""
            resumes = (f"; {plural(len(left), 'checkpoint')} left in {Path(left[0]).parent} (the same command "
                       "resumes from them)") if left else ""
            raise LifelongError(f"{len(failures)} of {plural(len(jobs), 'training job')} failed{kept}: "
                                + "; ".join(failures) + resumes)
        return ids
