"""The public Python API: a skill library over a knowledge base.

``Library`` is a thin facade: tasks, train, compose, evaluate, report. It is the coordinator of the
architecture: it plans jobs, hands them to an executor, and is the only writer to the database. The work is
done by the rooms behind it: :mod:`lifelong.store` (sessions, weights, tags, evaluations), :mod:`lifelong.training`
(run requests, jobs, storing results), :mod:`lifelong.composition` (the operator registry), :mod:`lifelong.views`
(typed records) and :mod:`lifelong.plots` (figures).
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lifelong import plots
from lifelong.agents.a2c import A2CConfig, Budget, ProgressCallback
from lifelong.agents.networks import state_arrays, state_tensors
from lifelong.composition import Composed, Constituent, check_requirements, checked_coefficients, compose, operator
from lifelong.errors import InputError
from lifelong.evaluation import RANDOM, EvalResult, Policy, evaluate_policy, run_trajectory
from lifelong.paths import output_folder, png_file
from lifelong.representation import FULL
from lifelong.scheduler import OnJob, TrainJob, parallel_map
from lifelong.solve import Check, Limits, Solution
from lifelong.store import Constituents, Store
from lifelong.tasks import TaskSpec, builtin_tasks, resolve_reward
from lifelong.training import FEW_ROBOTS, ComposeRun, FineTuneRun, FineTuning, Trainer, TrainRun
from lifelong.views import EvaluationSummary, ImportedBundle, SkillInfo, TaskInfo, TaskView

if TYPE_CHECKING:
    from lifelong.diagnostics import Diagnosis


class Library:
    """A knowledge base of tasks and skills. ``db`` is a path or SQLAlchemy URL (default ``$LIFELONG_DB`` or
    ``./skills.db``)."""

    def __init__(self, db: str | None = None) -> None:
        self.store = Store(db)
        self.engine = self.store.engine
        self._trainer = Trainer(self.store)

    @property
    def checkpoint_dir(self) -> Path:
        """Where ``lifelong train`` leaves the checkpoints of interrupted runs: beside a SQLite file
        (``skills.db`` → ``skills.db.checkpoints/``), so that a resume finds them from any working directory;
        for a server URL, a folder named for it under ``~/.cache/lifelong/checkpoints``."""
        url = self.engine.url
        if url.get_backend_name() == "sqlite" and url.database and url.database != ":memory:":
            database = Path(url.database).expanduser().resolve()
            return database.with_name(database.name + ".checkpoints")
        digest = hashlib.sha256(url.render_as_string(hide_password=True).encode()).hexdigest()[:16]
        return Path.home() / ".cache" / "lifelong" / "checkpoints" / digest

    # --- tasks ----------------------------------------------------------------------------------------------

    def add_task(self, spec: TaskSpec, exist_ok: bool = False) -> TaskSpec:
        """Store a task; a compound's constituents must already be in the library. An AND's identity is its set
        of primitives, so a second AND of the same set is refused, naming the first. With ``exist_ok``, a task
        already stored with this very definition is returned as it is (a script can run twice); one stored
        under the name with another definition is still refused."""
        if exist_ok:
            stored = self.store.find_task(spec.name)
            if stored == spec:
                return stored
            if stored is not None:
                raise InputError(f"a task named {spec.name!r} is already stored with another definition; choose "
                                 "another name")
        if spec.kind == "and":
            stored = {t.name: t for t in self.store.tasks()}
            # the paper's compounds count too, where this library's tasks of their constituents' names are theirs
            builtin = [t for t in builtin_tasks().values() if t.kind == "and" and t.name not in stored
                       and all(stored.get(c.name, c) == c for c in t.constituents)]
            known = {t.name: t for t in (*builtin, *stored.values())}
            same = [t.name for t in known.values() if t.kind == "and" and t.name != spec.name
                    and set(t.constituent_names) == set(spec.constituent_names)]
            if same:
                raise InputError(f"task {spec.name} would be {' AND '.join(spec.constituent_names)}, which is task "
                                 f"{same[0]} already; use {same[0]}")
            for part in spec.constituents:
                self._stored(part)
        self.store.add_task(spec)
        return spec

    def add_task_file(self, path: str | Path, exist_ok: bool = False) -> TaskSpec:
        """Store the task a task file defines (``lifelong add-task NAME --from-file``); an AND's constituents are
        looked up in this library."""
        from lifelong.tasks import task_from_file

        return self.add_task(task_from_file(path, self.task), exist_ok=exist_ok)

    def add_builtin_tasks(self) -> list[str]:
        """Add whichever of the paper's p1-p3 and C1-C4 are missing. Coordinators sharing a knowledge base may
        do this at once: a task another one stored meanwhile is taken as it is (if it is the paper's)."""
        added = []
        for name, spec in builtin_tasks().items():
            if self.store.find_task(name) is not None:
                continue
            try:
                self.add_task(spec)
                added.append(name)
            except InputError:
                if self.store.find_task(name) != spec:  # not a concurrent store of the same task: a real refusal
                    raise
        return added

    def task(self, name: str) -> TaskSpec:
        """The task ``name``. The paper's tasks (p1-p3, C1-C4) are there in every library: the first run or
        compound that needs one in a library without it stores the missing ones, so ``lifelong train p1`` works
        on a fresh database (looking one up writes nothing)."""
        spec = self.store.find_task(name)
        if spec is not None:
            return spec
        if name in builtin_tasks():
            return builtin_tasks()[name]
        return self.store.get_task(name)

    def _stored(self, spec: TaskSpec) -> TaskSpec:
        """``spec``, making sure the knowledge base holds it (a paper task used for the first time)."""
        if spec.name in builtin_tasks() and self.store.find_task(spec.name) is None:
            self.add_builtin_tasks()
        return spec

    def tasks(self) -> list[TaskSpec]:
        return self.store.tasks()

    # --- training -------------------------------------------------------------------------------------------

    def train(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
              scaffolded: bool = True, config: A2CConfig = A2CConfig(), trials: int = 1,
              executor: str = "process", workers: int | None = None, checkpoint_dir: str | Path | None = None,
              on_job: OnJob | None = None, on_episode: ProgressCallback | None = None,
              arena: str | None = None, log_dir: str | Path | None = None, reuse: bool = False) -> list[int]:
        """Train ``trials`` skills for ``task`` from scratch (seeds ``seed``, ``seed + 1``...); returns skill ids.

        With ``checkpoint_dir``, Ctrl-C leaves one checkpoint per unfinished run there and raises
        :class:`Interrupted`; calling ``train`` again with the same arguments resumes them. ``arena`` (a
        built-in name or .toml path) replaces the task's scaffolded arena for these runs. With ``log_dir``,
        each run logs its losses, entropy, explained variance, episode rewards and throughput to
        ``log_dir/<run name>/`` (:mod:`lifelong.agents.logger`). With ``reuse``, a seed already trained with
        exactly these settings is not trained again: its stored skill is returned instead.
        """
        jobs = self._jobs(task, representation, budget, seed, scaffolded, config, trials, arena)
        done = {i: self.store.same_run(j) for i, j in enumerate(jobs)} if reuse else {}
        done = {i: skill for i, skill in done.items() if skill is not None}
        jobs = [j for i, j in enumerate(jobs) if i not in done]
        if checkpoint_dir is not None:
            Path(checkpoint_dir).mkdir(parents=True, exist_ok=True)
            jobs = [replace(j, checkpoint=str(Path(checkpoint_dir) / f"{j.name}.safetensors")) for j in jobs]
        if log_dir is not None:
            jobs = [replace(j, log_dir=str(output_folder(log_dir, "training logs"))) for j in jobs]
        trained = iter(self._trainer.run(jobs, executor, workers, on_job=on_job, on_episode=on_episode) if jobs else [])
        return [done[i] if i in done else next(trained) for i in range(trials)]

    def same_runs(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
                  scaffolded: bool = True, config: A2CConfig = A2CConfig(), trials: int = 1,
                  arena: str | None = None) -> list[int | None]:
        """For each run ``train`` would start, the stored skill already trained with exactly its settings."""
        return [self.store.same_run(j)
                for j in self._jobs(task, representation, budget, seed, scaffolded, config, trials, arena, False)]

    def _jobs(self, task: str, representation: int, budget: Budget, seed: int, scaffolded: bool, config: A2CConfig,
              trials: int, arena: str | None, record: bool = True) -> list[TrainJob]:
        """The runs of ``train``: seeds ``seed`` ... ``seed + trials - 1``, in ``arena`` if given. ``record``
        stores their initial networks (a job to run needs them; a lookup does not)."""
        spec = self.task(task)
        if record:
            self._stored(spec)
        if arena is not None:
            from lifelong.arenas import arena_to_dict

            spec = spec.model_copy(update={"scaffold_arena": arena_to_dict(spec.resolve_arena(arena))})
            scaffolded = True
        if not record:
            return [TrainJob(spec, representation, budget, seed + i, scaffolded, config) for i in range(trials)]
        return [self._trainer.job(spec, representation, budget, seed + i, scaffolded, config) for i in range(trials)]

    def train_many(self, tasks: Sequence[str], budget: Budget = Budget(20, 5000), representation: int = FULL,
                   seed: int = 0, executor: str = "process", workers: int | None = None,
                   config: A2CConfig = A2CConfig()) -> list[int]:
        """Train one skill for each task, in parallel; returns the skill ids. With one seed and representation
        #1 they all start from one stored initial network (what task arithmetic needs)."""
        jobs = [self._trainer.job(self._stored(self.task(t)), representation, budget, seed, True, config)
                for t in tasks]
        return self._trainer.run(jobs, executor, workers)

    def train_tagged(self, runs: Sequence[TrainRun], budget: Budget, executor: str = "process",
                     workers: int | None = None, config: A2CConfig = A2CConfig()) -> dict[str, int]:
        """Train each run whose tag is not stored yet, in parallel; returns tag -> skill id for all of them.
        What makes experiments resumable.

        A stored run is reused only if it was trained with the same budget and ``config``; otherwise this
        refuses (mixing hyperparameters in one table would be silent nonsense)."""
        runs = [_record(r, TrainRun, "train_tagged", "tag, task, representation, scaffolded, seed") for r in runs]
        todo = []
        for run in runs:
            skill_id = self.store.skill_id_by_tag(run.tag)
            if skill_id is None:
                todo.append(run)
                continue
            stored, trained = self.store.trained_with(skill_id)
            if stored != asdict(config) or trained != budget:
                raise InputError(f"run {run.tag!r} is stored (skill {skill_id}) with other settings "
                                 f"({trained.episodes} x {trained.steps} steps, {stored}); use a fresh --db for "
                                 "this one")
        if todo:
            jobs = [self._trainer.job(self._stored(self.task(r.task)), r.representation, budget, r.seed,
                                      r.scaffolded, config, r.tag) for r in todo]
            self._trainer.run(jobs, executor, workers)
        return {r.tag: self.store.skill_id_by_tag(r.tag) for r in runs}

    def missing_primitives(self, task: str, representation: int) -> list[str]:
        """Constituents of ``task`` with no trained skill of ``representation``."""
        return [c for c in self.task(task).constituent_names
                if self.store.latest_skill_id(c, origin="trained", representation=representation) is None]

    def fine_tune(self, skill_id: int, budget: Budget, seed: int = 0, tag: str | None = None,
                  settings: FineTuning = FEW_ROBOTS) -> int:
        """Continue training a (composed) skill in its task's training arena; the result's parent is it.
        ``settings`` sets its robots and learning rate (default ``lifelong.FEW_ROBOTS``: 4 robots at lr 0.005;
        ``FineTuning()`` keeps the skill's own)."""
        return self.fine_tune_many([FineTuneRun(skill_id, budget, seed, tag, settings)], "inline")[0]

    def fine_tune_many(self, runs: Sequence[FineTuneRun], executor: str = "process",
                       workers: int | None = None) -> list[int]:
        """Fine-tune several skills in parallel; returns the new skill ids in the order of ``runs``."""
        runs = [_record(r, FineTuneRun, "fine_tune_many", "skill id, budget, seed, tag") for r in runs]
        jobs = [self._trainer.fine_tune_job(r) for r in runs]
        return self._trainer.run(jobs, executor, workers, "fine-tuned", [[(r.skill, "fine-tuned-from")] for r in runs])

    # --- composition ----------------------------------------------------------------------------------------

    def compose(self, task: str, method: str = "1", coefficients: Sequence[float] | None = None,
                train_missing: bool = False, fine_tune: Budget | None = None, budget: Budget = Budget(20, 5000),
                seed: int = 0, executor: str = "process", workers: int | None = None,
                representation: int | None = None, fine_tuning: FineTuning = FEW_ROBOTS) -> int:
        """Compose ``task`` from its constituents' latest trained skills (training the missing ones first if
        allowed, in parallel), store it with its lineage, optionally fine-tune it (with ``fine_tuning``'s
        changes to the skill's hyperparameters); returns the final skill id. A second call trains nothing.

        ``method`` names an operator of ``lifelong.composition.OPERATORS``; ``representation`` defaults to the
        operator's own (2 for method 2, 1 for the others).
        """
        spec = self.task(task)
        if spec.kind != "and":
            raise InputError(f"task {task!r} is a primitive; only an AND task can be composed")
        op = operator(method)
        representation = op.representation if representation is None else representation
        if fine_tune is not None:
            spec.reward_function()  # an unresolvable reward stops here, before a composed skill is stored
        missing = self.missing_primitives(task, representation)
        if missing and not train_missing:
            raise InputError(f"{task}: no trained skill (representation {representation}) for "
                             f"{', '.join(missing)}; train them or pass --train-missing")
        if missing:
            self.train_many(missing, budget, representation, seed, executor, workers)
        skills = [self.store.latest_skill_id(c, origin="trained", representation=representation)
                  for c in spec.constituent_names]
        composed = self.compose_skills(task, skills, method, coefficients)
        return composed if fine_tune is None else self.fine_tune(composed, fine_tune, seed, settings=fine_tuning)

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
        jobs: dict[int, tuple] = {}
        for i, run in enumerate(runs):
            try:
                jobs[i] = self._composition(run)
            except InputError as exc:
                if refused is None:
                    raise
                refused[i] = str(exc)
        order = sorted(jobs)
        ids: dict[int, int] = {}

        def store(index: int, composed: Composed) -> None:
            i = order[index]
            run, sources = runs[i], jobs[i][3]
            if not all(np.isfinite(v).all() for net in (composed.actor, composed.critic) for v in net.values()):
                raise InputError(f"{run.task}: composing with coefficients {list(composed.coefficients)} gives "
                                 "weights that are not finite (they overflow); a composed parameter is Σ c_i θ_i, "
                                 "so give coefficients of a usual size (summing to 1 for a weighted average)")
            composed = composed._replace(actor=state_tensors(composed.actor), critic=state_tensors(composed.critic))
            ids[i] = self.store.add_composed(run.task, composed, sources, run.method, run.skills, run.tag)

        # numpy across processes (networks.state_arrays says why)
        sent = [(jobs[i][0], [_portable(p) for p in jobs[i][1]], jobs[i][2]) for i in order]
        parallel_map(_compose_job, sent, executor, workers, store)
        return [ids.get(i) for i in range(len(runs))]

    def _composition(self, run: ComposeRun) -> tuple[str, list, Sequence[float] | None, Constituents]:
        """What composing ``run`` needs, checked: (method, constituents, coefficients, their sources)."""
        spec, op = self.task(run.task), operator(run.method)
        sources = self.store.constituents(run.skills)
        if sorted(sources.tasks) != sorted(spec.constituent_names):
            raise InputError(f"{run.task} is {' AND '.join(spec.constituent_names)}; got skills of "
                             f"{', '.join(sorted(sources.tasks))}")
        coefficients = run.coefficients
        if coefficients is not None:  # numbers and finite, before any warning; the operator checks the rest
            coefficients = checked_coefficients(coefficients, negative=True)
        if op.calibrated and coefficients is None:
            coefficients = self._calibration(run.skills, sources.tasks)
        if op.shared_init and not sources.shares_init:
            warnings.warn(f"{run.task}: the constituent skills do not share an initialization; averaging the weights "
                          "of independently initialised networks is known to fail (train them with one seed)",
                          stacklevel=3)
        if op.averages and _unnormalized(coefficients, len(sources.parts)):
            total = sum(coefficients)
            warnings.warn(f"{run.task}: the coefficients sum to {total:g}, so the composed parameters, Σ c_i θ_i, "
                          f"are {total:g} × a weighted average; divide the coefficients by their sum for one",
                          stacklevel=3)
        check_requirements(op, sources.parts)
        self._stored(spec)
        return run.method, sources.parts, coefficients, sources

    def _calibration(self, skill_ids: Sequence[int], tasks: Sequence[str]) -> list[float]:
        """Each skill's confidence (inverse temperature) from its newest stored evaluation on its own task; a
        skill never evaluated there is evaluated first (5 trials x 2 x 2,000 steps, stored)."""
        from lifelong.value_composition import confidence

        scores = []
        for skill_id in skill_ids:
            score = self.store.own_task_reward_per_step(skill_id)
            if score is None:
                summary = self.evaluate(skill_id, trials=5, episodes=2, steps=2000)
                score = summary.mean_reward_per_episode / 2000
            scores.append(score)
        return [confidence(r) for r in scores]

    # --- solving --------------------------------------------------------------------------------------------

    def solve(self, task: str, target: float | None = None, target_reward: float | None = None,
              check: Check = Check(), limits: Limits = Limits(), seed: int = 0, executor: str = "process",
              workers: int | None = None) -> Solution:
        """A skill of ``task`` that meets the target, as cheaply as the library allows (lifelong.solve): reuse,
        compose, fine-tune in increments, and learn from scratch only as a last resort.

        ``target`` is a normalized score, (x − random) / (scratch − random), against the best skill of the task
        stored as learned from scratch; ``target_reward`` is a reward per check episode instead."""
        from lifelong.solve import Solver, SolveRequest
        from lifelong.solve import target_reward as reward_at

        if (target is None) == (target_reward is None):
            raise InputError("give the target either as a normalized score (--target 0.95) or as a reward per "
                             "check episode (--target-reward R), not both or neither")
        for value, what in ((target, "target"), (target_reward, "target reward")):
            if value is not None and not np.isfinite(value):
                raise InputError(f"the {what} must be a finite number, got {value}")
        spec = self.task(task)
        solver = Solver(self, check, limits, executor, workers)
        solver.constituents(spec, None)  # a missing constituent skill stops here, before anything is stored
        if target is not None:
            scratch = self.store.task_skill_ids(spec.name, newest=1_000, origin="trained")
            if not scratch:
                raise InputError(f"a normalized target needs a skill of {spec.name} learned from scratch as its "
                                 f"reference, and there is none; train one (`lifelong train {spec.name}`) or give "
                                 "the target as a reward per episode with --target-reward")
            reference = max(solver.rewards(spec, scratch))
            target_reward = reward_at(target, reference, solver.rewards(spec, [None])[0])
        return solver.solve([SolveRequest(spec.name, float(target_reward), seed)])[0]

    # --- evaluation -----------------------------------------------------------------------------------------

    def evaluate(self, skill_id: int, task: str | None = None, arena: str | None = None, trials: int = 10,
                 episodes: int = 5, steps: int = 2000, seed: int = 10_000) -> EvaluationSummary:
        """Evaluate a stored skill on ``task``'s reward (default: its own task) and store the result.

        Default arena: Test_Arena_4 for a compound task (Table III), the scaffolded arena for a primitive.
        """
        policy = self.store.policy(skill_id)
        spec = self.task(task or self.store.skill_task(skill_id))
        arena_spec = spec.resolve_arena(arena)
        result = evaluate_policy(policy, spec.reward_function(), arena_spec, trials, episodes, steps, seed)
        self.store.add_evaluation(skill_id, spec.name, arena_spec.name, result.per_trial, result.seeds, steps)
        return _summary(spec.name, skill_id, arena_spec.name, result, episodes)

    def evaluate_random(self, task: str, arena: str | None = None, trials: int = 10, episodes: int = 5,
                        steps: int = 2000, seed: int = 10_000) -> EvaluationSummary:
        """The uniform random policy on the same seeds (a baseline; not stored)."""
        spec = self.task(task)
        arena_spec = spec.resolve_arena(arena)
        result = evaluate_policy(RANDOM, spec.reward_function(), arena_spec, trials, episodes, steps, seed)
        return _summary(task, None, arena_spec.name, result, episodes)

    def stored_evaluation(self, skill_id: int | None, task: str, arena: str, episodes: int, steps: int,
                          seeds: list[int]) -> list[list[float]] | None:
        """Per-trial rewards of an evaluation already stored with exactly these settings."""
        if skill_id is None:
            return None
        return self.store.stored_evaluation(skill_id, task, arena, episodes, steps, seeds)

    def store_evaluation(self, skill_id: int, task: str, arena: str, per_trial: list[list[float]],
                         seeds: list[int], steps: int) -> None:
        self.store.add_evaluation(skill_id, task, arena, per_trial, seeds, steps)

    # --- skills ---------------------------------------------------------------------------------------------

    def skill_id_by_tag(self, tag: str) -> int | None:
        """The skill stored under an experiment's run tag, if any."""
        return self.store.skill_id_by_tag(tag)

    def latest_skill_id(self, task: str, origin: str | None = None, method: str | None = None,
                        representation: int | None = None) -> int | None:
        return self.store.latest_skill_id(task, origin, method, representation)

    def training_curve(self, skill_id: int) -> list[float]:
        """Per-episode training rewards of a trained or fine-tuned skill."""
        return self.store.training_curve(skill_id)

    def policy(self, skill_id: int) -> Policy:
        """A stored skill's actor as an evaluable policy (weights verified)."""
        return self.store.policy(skill_id)

    # --- bundles --------------------------------------------------------------------------------------------

    def export_skills(self, skill_ids: Sequence[int], path: str | Path) -> list[int]:
        """Write the skills, with their whole lineage, tasks and initial networks, to a bundle file (a zip of
        JSON and safetensors with a sha256 manifest; docs/cli.md). Returns every skill id it holds."""
        if not skill_ids:
            raise InputError("name at least one skill to export")
        return self.store.export_bundle(skill_ids, path)

    def import_skills(self, path: str | Path) -> ImportedBundle:
        """Read a bundle into this library in one transaction: every part verified, ids mapped, lineage kept,
        tasks of the same name and definition reused (another definition is refused). Rewards are never
        imported as code: ``missing_rewards`` names those this process cannot resolve, which a plugin must
        register before those tasks are trained or evaluated."""
        done = self.store.import_bundle(path)
        missing = []
        for ref in done.rewards:
            try:
                resolve_reward(ref)
            except InputError:
                missing.append(ref)
        return ImportedBundle(done.skills, done.reused_skills, done.tasks_added, done.tasks_reused, missing)

    # --- report and figures ---------------------------------------------------------------------------------

    def report(self) -> list[TaskView]:
        """Every task with its skills, lineage, training budget, curve and last evaluation."""
        return self.store.report()

    def task_info(self, name: str) -> TaskInfo:
        """A task's definition (arenas by name) and a line per skill."""
        spec = self.task(name)
        view = next((t for t in self.report() if t.name == spec.name), None)
        return TaskInfo(spec.name, spec.kind, spec.description, spec.reward, list(spec.features),
                        spec.scaffold_arena["name"], spec.test_arena["name"], list(spec.constituent_names),
                        view.skills if view else [])

    def skill_info(self, skill_id: int) -> SkillInfo:
        """Everything stored about one skill except its weights."""
        return self.store.skill_info(skill_id)

    def plot_curves(self, skill_ids: Sequence[int], path: str | Path) -> Path:
        """The skills' training curves as PNG: one mean ± std band per task (skills of different tasks are
        never averaged together)."""
        path = png_file(path)
        if not skill_ids:
            raise InputError("name at least one trained skill whose curve to plot")
        groups: dict[str, list[list[float]]] = {}
        for skill in skill_ids:
            curve = self.training_curve(skill)
            if not curve:
                raise InputError(f"skill {skill} has no training curve (it was composed, not trained)")
            groups.setdefault(self.store.skill_task(skill), []).append(curve)
        for task, curves in groups.items():
            if len({len(c) for c in curves}) != 1:
                raise InputError(f"the {task} skills' training curves have different lengths "
                                 f"({', '.join(str(len(c)) for c in curves)} episodes); plot them apart")
        return plots.curves_png(groups, f"skills {', '.join(map(str, skill_ids))}", path)

    def diagnose(self, task: str, skill_id: int | None = None, arena: str | None = None, trials: int = 5,
                 steps: int = 2000, seed: int = 10_000, figure: str | Path | None = None) -> Diagnosis:
        """Why a composition of ``task`` fails (lifelong.diagnostics): its conflicts, each constituent's failure
        share, the interpolation barrier between each pair of constituents and the dwell spots, for ``skill_id``
        (default: the task's newest composed skill) and the constituent skills it was built from."""
        from lifelong.diagnostics import barrier_height, diagnose, interpolation_barrier

        figure = png_file(figure) if figure is not None else None
        spec = self.task(task)
        if spec.kind != "and":
            raise InputError(f"task {task!r} is a primitive; diagnose explains a compound's composition")
        if skill_id is None:
            skill_id = self.store.latest_skill_id(task, origin="composed")
            if skill_id is None:
                raise InputError(f"task {task} has no composed skill yet: `lifelong compose {task}` first, or name "
                                 "one with --skill")
        elif self.store.skill_task(skill_id) != task:
            raise InputError(f"skill {skill_id} is a skill of {self.store.skill_task(skill_id)}, not of {task}")
        parts = self._constituent_skills(skill_id, spec)
        arena_spec = spec.resolve_arena(arena)
        policies = {name: self.policy(i) for name, i in parts.items()}
        result = diagnose(spec, self.policy(skill_id), skill_id, policies, arena_spec, trials, steps, seed, figure)
        names = list(policies)
        curves = {f"{a}|{b}": interpolation_barrier(spec, policies[a], policies[b], arena_spec, trials, steps, seed)
                  for i, a in enumerate(names) for b in names[i + 1:]}
        return replace(result, barrier=curves, barrier_height={k: barrier_height(v) for k, v in curves.items()})

    def _constituent_skills(self, skill_id: int, spec: TaskSpec) -> dict[str, int]:
        """The constituent skills a skill was composed from (through any fine-tuning); for a skill learned from
        scratch, each constituent's newest trained skill."""
        seen = skill_id
        while True:
            info = self.store.skill_info(seen)
            parents = [p for p in info.parents if p.role == "constituent"]
            if parents:
                return {p.task: p.skill for p in parents}
            earlier = [p for p in info.parents if p.role == "fine-tuned-from"]
            if not earlier:
                break
            seen = earlier[0].skill
        out = {}
        for name in spec.constituent_names:
            found = self.store.latest_skill_id(name, origin="trained")
            if found is None:
                raise InputError(f"{name} has no trained skill to compare with; train it first")
            out[name] = found
        return out

    def trajectory_png(self, skill_id: int, arena: str | None, path: str | Path, steps: int = 1500,
                       seed: int = 10_000) -> Path:
        """Run a skill once from a random start and save its trajectory over the arena (like Fig. 10)."""
        path = png_file(path)
        spec = self.task(self.store.skill_task(skill_id))
        arena_spec, policy = spec.resolve_arena(arena), self.policy(skill_id)
        # the same start and draws as a one-trial evaluation from this seed, so its reward is this path's
        reward = evaluate_policy(policy, spec.reward_function(), arena_spec, 1, 1, steps, seed).mean
        info = self.store.skill_info(skill_id)
        origin = f"composed by method {info.method}" if info.method else info.origin
        caption = [f"skill {skill_id}: {spec.name} v{info.version}, {origin}",
                   f"{arena_spec.name}, seed {seed}, {steps:,} steps: reward {reward:.1f} on {spec.name}'s reward"]
        return plots.trajectory_png(run_trajectory(policy, arena_spec, steps, seed), path, caption)


def _compose_job(job: tuple[str, list[Constituent], Sequence[float] | None]) -> Composed:
    """One composition, a pure function of the constituents, run in a worker: numpy in, numpy out."""
    method, parts, coefficients = job
    composed = compose(method, [_portable(p, state_tensors) for p in parts], coefficients)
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


def _summary(task: str, skill: int | None, arena: str, result: EvalResult, episodes: int) -> EvaluationSummary:
    return EvaluationSummary(task, skill, arena, len(result.per_trial), episodes, result.mean, result.std,
                             result.trial_means.tolist())


def _record(run, kind: type, called: str, fields: str):
    """``run`` as a ``kind`` record; the tuples these methods took before 0.1.0 still work, with a warning."""
    if isinstance(run, kind):
        return run
    warnings.warn(f"{called} with ({fields}) tuples is deprecated: pass lifelong.{kind.__name__} records",
                  DeprecationWarning, stacklevel=3)
    return kind(*run)
