"""The public Python API: a skill library over a knowledge base.

``Library`` is the coordinator of DESIGN.md: it plans jobs, hands them to an executor, and is the only writer
to the database.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import asdict, replace
from importlib.metadata import version as package_version
from pathlib import Path

import sqlalchemy.exc
from sqlalchemy.orm import Session

import skills_db
from lifelong.agents.a2c import A2CConfig, Budget, ProgressCallback, TrainResult
from lifelong.agents.networks import architecture, initial_networks
from lifelong.composition import METHODS, Constituent, compose
from lifelong.errors import InputError, Interrupted, LifelongError
from lifelong.evaluation import DRAWS, RANDOM, EvalResult, Policy, evaluate_policy, run_trajectory
from lifelong.representation import FULL, features_for
from lifelong.scheduler import OnJob, TrainJob, run_jobs
from lifelong.tasks import TaskSpec, builtin_tasks
from skills_db import NewRun, NewSkill
from skills_db import repository as repo


class Library:
    """A knowledge base of tasks and skills. ``db`` is a path or SQLAlchemy URL (default ``$LIFELONG_DB`` or
    ``./skills.db``)."""

    def __init__(self, db: str | None = None) -> None:
        try:
            self.engine = skills_db.open_engine(db)
        except skills_db.SchemaTooNew as exc:
            raise InputError(str(exc)) from None
        except (sqlalchemy.exc.ArgumentError, sqlalchemy.exc.OperationalError, ModuleNotFoundError) as exc:
            raise InputError(f"cannot open the knowledge base {skills_db.database_url(db)!r}: "
                             f"{str(exc).splitlines()[0]}; give --db a writable path or a SQLAlchemy URL") from None

    @contextmanager
    def _write(self):
        with Session(self.engine) as session, session.begin(), _translated():
            yield session

    @contextmanager
    def _read(self):
        with Session(self.engine) as session, _translated():
            yield session

    # --- tasks ----------------------------------------------------------------------------------------------

    def add_task(self, spec: TaskSpec) -> TaskSpec:
        """Store a task; a compound's constituents must already be in the library."""
        with self._write() as s:
            repo.add_task(s, spec.model_dump(mode="json"), list(spec.constituent_names))
        return spec

    def add_builtin_tasks(self) -> list[str]:
        """Add whichever of the paper's p1-p3 and C1-C4 are missing."""
        with self._read() as s:
            have = {t.name for t in repo.list_tasks(s)}
        added = [self.add_task(t).name for name, t in builtin_tasks().items() if name not in have]
        return added

    def task(self, name: str) -> TaskSpec:
        """The stored task ``name``. The paper's tasks (p1-p3, C1-C4) are there in every library: the first
        use of one in a library without it registers the missing ones, so ``lifelong train p1`` works on a
        fresh database."""
        with self._read() as s:
            row = repo.find_task(s, name)
            if row is not None:
                return TaskSpec.model_validate(row.spec)
        if name in builtin_tasks():
            self.add_builtin_tasks()
        with self._read() as s:
            return TaskSpec.model_validate(repo.get_task(s, name).spec)

    def tasks(self) -> list[TaskSpec]:
        with self._read() as s:
            return [TaskSpec.model_validate(t.spec) for t in repo.list_tasks(s)]

    # --- training -------------------------------------------------------------------------------------------

    def train(self, task: str, representation: int = FULL, budget: Budget = Budget(20, 5000), seed: int = 0,
              scaffolded: bool = True, config: A2CConfig = A2CConfig(), trials: int = 1,
              executor: str = "process", workers: int | None = None, checkpoint_dir: str | Path | None = None,
              on_job: OnJob | None = None, on_episode: ProgressCallback | None = None,
              arena: str | None = None) -> list[int]:
        """Train ``trials`` skills for ``task`` from scratch (seeds ``seed``, ``seed + 1``...); returns skill ids.

        With ``checkpoint_dir``, Ctrl-C leaves one checkpoint per unfinished run there and raises
        :class:`Interrupted`; calling ``train`` again with the same arguments resumes them. ``arena`` (a
        built-in name or .toml path) replaces the task's scaffolded arena for these runs.
        """
        spec = self.task(task)
        if arena is not None:
            from arenas import arena_to_dict

            spec = spec.model_copy(update={"scaffold_arena": arena_to_dict(self._arena(spec, arena))})
            scaffolded = True
        jobs = []
        for i in range(trials):
            job = self._job(spec, representation, budget, seed + i, scaffolded, config)
            if checkpoint_dir is not None:
                name = (f"{task}-rep{representation}-{'scaffold' if scaffolded else 'test'}-seed{seed + i}-"
                        f"{budget.episodes}x{budget.steps}-n{config.n_steps}-g{config.gamma:g}.safetensors")
                Path(checkpoint_dir).mkdir(parents=True, exist_ok=True)
                job = replace(job, checkpoint=str(Path(checkpoint_dir) / name))
            jobs.append(job)
        return self._run_and_store(jobs, executor, workers, on_job=on_job, on_episode=on_episode)

    def train_many(self, tasks: Sequence[str], budget: Budget = Budget(20, 5000), representation: int = FULL,
                   seed: int = 0, executor: str = "process", workers: int | None = None,
                   config: A2CConfig = A2CConfig()) -> list[int]:
        """Train one skill for each task, in parallel; returns the skill ids. With one seed and representation
        #1 they all start from one stored initial network (what task arithmetic needs)."""
        jobs = [self._job(self.task(t), representation, budget, seed, True, config) for t in tasks]
        return self._run_and_store(jobs, executor, workers)

    def train_tagged(self, runs: Sequence[tuple[str, str, int, bool, int]], budget: Budget,
                     executor: str = "process", workers: int | None = None,
                     config: A2CConfig = A2CConfig()) -> dict[str, int]:
        """Train each run ``(tag, task, representation, scaffolded, seed)`` whose tag is not stored yet, in
        parallel; returns tag -> skill id for all of them. What makes experiments resumable.

        A stored run is reused only if it was trained with the same budget and ``config``; otherwise this
        refuses (mixing hyperparameters in one table would be silent nonsense)."""
        todo = []
        for run in runs:
            skill_id = self.skill_id_by_tag(run[0])
            if skill_id is None:
                todo.append(run)
                continue
            with self._read() as s:
                skill = repo.get_skill(s, skill_id)
                stored, steps = skill.hyperparameters, (skill.run.episodes, skill.run.steps_per_episode)
            if stored != asdict(config) or steps != (budget.episodes, budget.steps):
                raise InputError(f"run {run[0]!r} is stored (skill {skill_id}) with other settings "
                                 f"({steps[0]} x {steps[1]} steps, {stored}); use a fresh --db for this one")
        if todo:
            jobs = [self._job(self.task(task), rep, budget, seed, scaffolded, config, tag)
                    for tag, task, rep, scaffolded, seed in todo]
            self._run_and_store(jobs, executor, workers)
        return {r[0]: self.skill_id_by_tag(r[0]) for r in runs}

    def _job(self, spec: TaskSpec, representation: int, budget: Budget, seed: int, scaffolded: bool,
             config: A2CConfig, tag: str | None = None) -> TrainJob:
        """A training job starting from the seed's initial networks, recorded in the knowledge base."""
        features = features_for(representation, spec.features)
        actor, critic = initial_networks(features, config.hidden, seed)
        with self._write() as s:
            init_id = repo.add_initialization(s, list(features), architecture(actor), seed, actor.state_dict(),
                                              critic.state_dict()).id
        return TrainJob(spec, representation, budget, seed, scaffolded, config, init_id=init_id, tag=tag)

    def _run_and_store(self, jobs: Sequence[TrainJob], executor: str, workers: int | None,
                       origin: str = "trained", lineage: Sequence[Sequence[tuple[int, str]]] | None = None,
                       on_job: OnJob | None = None, on_episode: ProgressCallback | None = None) -> list[int]:
        """Run jobs and store each result as soon as it comes back (so an interrupted batch keeps what
        finished); ``lineage[i]`` are job i's parents."""
        stored: dict[int, int] = {}

        def store(index: int, outcome) -> None:
            if outcome.result is not None:
                stored[index] = self._store(outcome.job, outcome.result, origin, lineage[index] if lineage else ())
            if on_job is not None:
                on_job(index, outcome)

        outcomes = run_jobs(jobs, executor, workers, store, on_episode)
        ids = [stored[i] for i in sorted(stored)]
        stopped = [o.job.checkpoint for o in outcomes if o.interrupted]
        if stopped:
            raise Interrupted(f"training interrupted; {len(ids)} run(s) finished and were stored, "
                              f"{len(stopped)} left checkpoints", ", ".join(c for c in stopped if c))
        failures = [o.error for o in outcomes if o.error]
        if failures:
            raise LifelongError(f"{len(failures)} of {len(jobs)} training job(s) failed (the others were stored): "
                                + "; ".join(failures))
        return ids

    def _store(self, job: TrainJob, result: TrainResult, origin: str, parents: Sequence[tuple[int, str]]) -> int:
        arena = job.task.arena(job.scaffolded).name
        skill = NewSkill(origin=origin, representation=job.representation, features=list(job.features),
                         architecture=result.architecture, hyperparameters=asdict(job.config), arena=arena,
                         actor=result.actor, critic=result.critic, seed=job.seed, init_id=job.init_id,
                         tag=job.tag)
        run = NewRun(job.budget.episodes, job.budget.steps, result.episode_rewards, result.steps,
                     result.wall_time, package_version("lifelong"))
        with self._write() as s:
            return repo.add_skill(s, job.task.name, skill, list(parents), run).id

    def missing_primitives(self, task: str, representation: int) -> list[str]:
        """Constituents of ``task`` with no trained skill of ``representation``."""
        spec = self.task(task)
        with self._read() as s:
            return [c for c in spec.constituent_names
                    if repo.latest_skill(s, c, origin="trained", representation=representation) is None]

    # --- composition ----------------------------------------------------------------------------------------

    def compose(self, task: str, method: str = "1", coefficients: Sequence[float] | None = None,
                train_missing: bool = False, fine_tune: Budget | None = None, budget: Budget = Budget(20, 5000),
                seed: int = 0, executor: str = "process", workers: int | None = None,
                representation: int | None = None) -> int:
        """Compose ``task`` from its constituents' latest trained skills (training the missing ones first if
        allowed, in parallel), store it with its lineage, optionally fine-tune it; returns the final skill id.
        A second call trains nothing.

        ``method`` is one of ``lifelong.composition.METHODS``; ``representation`` defaults to 2 for method 2
        and to 1 otherwise (the ensemble also takes task-specific skills).
        """
        spec = self.task(task)
        if spec.kind != "and":
            raise InputError(f"task {task!r} is a primitive; only an AND task can be composed")
        if method not in METHODS:
            raise InputError(f"unknown composition method {method!r}: choose one of {', '.join(METHODS)}")
        if representation is None:
            representation = 2 if method == "2" else FULL
        missing = self.missing_primitives(task, representation)
        if missing and not train_missing:
            raise InputError(f"{task}: no trained skill (representation {representation}) for "
                             f"{', '.join(missing)}; train them or pass --train-missing")
        if missing:
            self.train_many(missing, budget, representation, seed, executor, workers)
        with self._read() as s:
            skills = [repo.latest_skill(s, c, origin="trained", representation=representation).id
                      for c in spec.constituent_names]
        composed = self.compose_skills(task, skills, method, coefficients)
        return composed if fine_tune is None else self.fine_tune(composed, fine_tune, seed)

    def compose_skills(self, task: str, skill_ids: Sequence[int], method: str = "1",
                       coefficients: Sequence[float] | None = None, tag: str | None = None) -> int:
        """Compose ``task`` from the given constituent skills (one per constituent) and store it with its
        lineage; returns the composed skill's id."""
        spec = self.task(task)
        with self._read() as s:
            skills = [repo.get_skill(s, i) for i in skill_ids]
            names = sorted(k.task.name for k in skills)
            if names != sorted(spec.constituent_names):
                raise InputError(f"{task} is {' AND '.join(spec.constituent_names)}; got skills of "
                                 f"{', '.join(names)}")
            parts = [Constituent(*repo.load_weights(k), tuple(k.features),
                                 repo.load_initialization(k.init) if k.init else None) for k in skills]
            arch, hyper = skills[0].architecture, skills[0].hyperparameters
            representation = skills[0].representation
            # one seed and width means one full initial network (representation 2 cuts columns from it)
            shared_init = all(k.init is not None for k in skills) and len(
                {(k.init.seed, k.init.architecture["hidden"]) for k in skills}) == 1
        if method in ("1", "2") and not shared_init:
            warnings.warn(f"{task}: the constituent skills do not share an initialization; averaging the weights "
                          "of independently initialised networks is known to fail (train them with one seed)",
                          stacklevel=2)
        composed = compose(method, parts, coefficients)
        arch = {**arch, "inputs": len(composed.features), "hidden": int(composed.actor["0.bias"].shape[0])}
        with self._write() as s:
            return repo.add_skill(s, task, NewSkill(
                origin="composed", representation=representation, features=list(composed.features),
                architecture=arch, hyperparameters=hyper, arena="-", actor=composed.actor, critic=composed.critic,
                method=method, coefficients=list(composed.coefficients), tag=tag),
                parents=[(i, "constituent") for i in skill_ids]).id

    def fine_tune(self, skill_id: int, budget: Budget, seed: int = 0, tag: str | None = None) -> int:
        """Continue training a (composed) skill in its task's training arena; the result's parent is it."""
        return self.fine_tune_many([(skill_id, budget, seed, tag)], "inline")[0]

    def fine_tune_many(self, runs: Sequence[tuple[int, Budget, int, str | None]], executor: str = "process",
                       workers: int | None = None) -> list[int]:
        """Fine-tune several skills ``(skill id, budget, seed, tag)`` in parallel; returns the new skill ids."""
        jobs, lineage = [], []
        with self._read() as s:
            for skill_id, budget, seed, tag in runs:
                skill = repo.get_skill(s, skill_id)
                actor, critic = repo.load_weights(skill)
                config = A2CConfig(**{**skill.hyperparameters, "hidden": skill.architecture["hidden"]})
                jobs.append(TrainJob(TaskSpec.model_validate(skill.task.spec), skill.representation, budget, seed,
                                     True, config, init=(actor, critic), init_features=tuple(skill.features),
                                     tag=tag))
                lineage.append([(skill_id, "fine-tuned-from")])
        return self._run_and_store(jobs, executor, workers, "fine-tuned", lineage)

    # --- evaluation -----------------------------------------------------------------------------------------

    def evaluate(self, skill_id: int, task: str | None = None, arena: str | None = None, trials: int = 10,
                 episodes: int = 5, steps: int = 2000, seed: int = 10_000) -> dict:
        """Evaluate a stored skill on ``task``'s reward (default: its own task) and store the result.

        Default arena: Test_Arena_4 for a compound task (Table III), the scaffolded arena for a primitive.
        """
        policy = self.policy(skill_id)
        with self._read() as s:
            own = repo.get_skill(s, skill_id).task.name
        spec = self.task(task or own)
        arena_spec = self._arena(spec, arena)
        result = evaluate_policy(policy, spec.reward_function(), arena_spec, trials, episodes, steps, seed)
        with self._write() as s:
            repo.add_evaluation(s, skill_id, arena_spec.name, result.per_trial, result.seeds, steps, spec.name, DRAWS)
        return self._summary(spec.name, skill_id, arena_spec.name, result, episodes)

    def evaluate_random(self, task: str, arena: str | None = None, trials: int = 10, episodes: int = 5,
                        steps: int = 2000, seed: int = 10_000) -> dict:
        """The uniform random policy on the same seeds (a baseline; not stored)."""
        spec = self.task(task)
        arena_spec = self._arena(spec, arena)
        result = evaluate_policy(RANDOM, spec.reward_function(), arena_spec, trials, episodes, steps, seed)
        return self._summary(task, None, arena_spec.name, result, episodes)

    @staticmethod
    def _arena(spec: TaskSpec, arena: str | None):
        from arenas import ArenaError, load_arena

        if arena is None:
            return spec.arena(scaffolded=spec.kind == "primitive")
        try:
            return load_arena(arena)
        except ArenaError as exc:
            raise InputError(str(exc)) from None

    @staticmethod
    def _summary(task: str, skill: int | None, arena: str, result: EvalResult, episodes: int) -> dict:
        return {"task": task, "skill": skill, "arena": arena, "trials": len(result.per_trial), "episodes": episodes,
                "mean_reward_per_episode": result.mean, "std_reward_per_episode": result.std,
                "per_trial": result.trial_means.tolist()}

    def plot_curves(self, skill_ids: Sequence[int], path: str | Path) -> Path:
        """Mean ± std band of the skills' training curves, as PNG."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        curves = [self.training_curve(i) for i in skill_ids]
        if not all(curves) or len({len(c) for c in curves}) != 1:
            raise InputError("plot curves needs trained skills with training curves of one length")
        data = np.array(curves)
        x = np.arange(1, data.shape[1] + 1)
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(x, data.mean(0), color="tab:blue")
        ax.fill_between(x, data.mean(0) - data.std(0), data.mean(0) + data.std(0), color="tab:blue", alpha=0.25)
        ax.set_xlabel("episode")
        ax.set_ylabel("reward per episode")
        ax.set_title(f"{len(curves)} skill(s): {', '.join(map(str, skill_ids))}")
        fig.tight_layout()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    def trajectory_png(self, skill_id: int, arena: str | None, path: str | Path, steps: int = 1500,
                       seed: int = 10_000) -> Path:
        """Run a skill once from a random start and save its trajectory over the arena (like Fig. 10)."""
        from arenas import save_png

        with self._read() as s:
            task = repo.get_skill(s, skill_id).task.name
        world = run_trajectory(self.policy(skill_id), self._arena(self.task(task), arena), steps, seed)
        return save_png(world.spec, path, world.trajectories[0], tuple(world.poses[0]),
                        tuple(world.blue[0]) if world.has_blue else None)

    def skill_id_by_tag(self, tag: str) -> int | None:
        """The skill stored under an experiment's run tag, if any."""
        with self._read() as s:
            row = repo.skill_by_tag(s, tag)
            return None if row is None else row.id

    def training_curve(self, skill_id: int) -> list[float]:
        """Per-episode training rewards of a trained or fine-tuned skill."""
        with self._read() as s:
            skill = repo.get_skill(s, skill_id)
            return list(skill.run.episode_rewards) if skill.run else []

    def policy(self, skill_id: int) -> Policy:
        """A stored skill's actor as an evaluable policy (weights verified)."""
        with self._read() as s:
            skill = repo.get_skill(s, skill_id)
            return Policy(repo.load_weights(skill)[0], skill.architecture, tuple(skill.features))

    def stored_evaluation(self, skill_id: int | None, task: str, arena: str, episodes: int, steps: int,
                          seeds: list[int]) -> list[list[float]] | None:
        """Per-trial rewards of an evaluation already stored with exactly these settings."""
        if skill_id is None:
            return None
        with self._read() as s:
            row = repo.find_evaluation(s, skill_id, task, arena, episodes, steps, seeds, DRAWS)
            return None if row is None else row.per_trial

    def store_evaluation(self, skill_id: int, task: str, arena: str, per_trial: list[list[float]],
                         seeds: list[int], steps: int) -> None:
        with self._write() as s:
            repo.add_evaluation(s, skill_id, arena, per_trial, seeds, steps, task, DRAWS)

    def latest_skill_id(self, task: str, origin: str | None = None, method: str | None = None,
                        representation: int | None = None) -> int | None:
        with self._read() as s:
            row = repo.latest_skill(s, task, origin, method, representation)
            return None if row is None else row.id

    # --- inspection -----------------------------------------------------------------------------------------

    def task_info(self, name: str) -> dict:
        """A task's definition (arenas by name) and a line per skill."""
        spec = self.task(name)
        task = next(t for t in self.report() if t["name"] == spec.name)
        return {"name": spec.name, "kind": spec.kind, "description": spec.description, "reward": spec.reward,
                "features": list(spec.features), "scaffold_arena": spec.scaffold_arena["name"],
                "test_arena": spec.test_arena["name"], "constituents": list(spec.constituent_names),
                "skills": [{k: v for k, v in sk.items() if k != "curve"} for sk in task["skills"]]}

    def skill_info(self, skill_id: int) -> dict:
        """Everything stored about one skill except its weights."""
        with self._read() as s:
            k = repo.get_skill(s, skill_id)
            return {
                "id": k.id, "task": k.task.name, "version": k.version, "origin": k.origin, "method": k.method,
                "coefficients": k.coefficients, "representation": k.representation, "features": k.features,
                "architecture": k.architecture, "hyperparameters": k.hyperparameters, "seed": k.seed,
                "arena": k.arena, "tag": k.tag, "actor_sha256": k.actor_sha256, "critic_sha256": k.critic_sha256,
                "initialization": None if k.init is None else {"id": k.init.id, "seed": k.init.seed},
                "parents": [{"skill": p.parent_id, "task": p.parent.task.name, "version": p.parent.version,
                             "role": p.role} for p in k.parents],
                "run": None if k.run is None else {
                    "episodes": k.run.episodes, "steps_per_episode": k.run.steps_per_episode,
                    "episode_rewards": k.run.episode_rewards, "wall_time_s": k.run.wall_time,
                    "package_version": k.run.package_version, "machine": k.run.machine},
                "evaluations": [{"task": e.task, "arena": e.arena, "trials": e.trials, "episodes": e.episodes,
                                 "steps": e.steps_per_episode, "mean": e.mean, "std": e.std} for e in k.evaluations],
                "created_at": k.created_at.isoformat()}

    # --- report ---------------------------------------------------------------------------------------------

    def report(self) -> list[dict]:
        """Every task with its skills, lineage, training budget, curve and last evaluation (plain data)."""
        with self._read() as s:
            out = []
            for t in repo.report(s):
                skills = []
                for k in t.skills:
                    last = k.evaluations[-1] if k.evaluations else None
                    skills.append({
                        "id": k.id, "version": k.version, "origin": k.origin, "method": k.method,
                        "representation": k.representation,
                        "parents": [f"{p.parent.task.name} v{p.parent.version} ({p.role})" for p in k.parents],
                        "budget": f"{k.run.episodes}x{k.run.steps_per_episode}" if k.run else None,
                        "curve": k.run.episode_rewards if k.run else [],
                        "last_evaluation": None if last is None else
                        {"arena": last.arena, "mean": last.mean, "std": last.std, "trials": last.trials}})
                out.append({"name": t.name, "kind": t.kind, "description": t.description,
                            "constituents": [c.name for c in t.constituents], "skills": skills})
            return out


@contextmanager
def _translated():
    """Knowledge-base errors reach users as library errors: bad input for missing/conflicting names."""
    try:
        yield
    except (skills_db.NotFound, skills_db.Conflict) as exc:
        raise InputError(str(exc)) from None
    except skills_db.CorruptWeights as exc:
        raise LifelongError(str(exc)) from None
