"""The public Python API: a skill library over a knowledge base.

``Library`` is a facade and nothing else: every method hands its call to the room that does the work, so the
logic lives, and is tested, in one place each. The rooms: :mod:`lifelong.rooms.store` (sessions, weights, tags,
evaluations, lineage), :mod:`lifelong.rooms.catalog` (tasks and the AND identity rule), :mod:`lifelong.rooms.training`
(runs, jobs, storing results), :mod:`lifelong.rooms.composer` (checks, calibration, composing in parallel),
:mod:`lifelong.rooms.evaluator` (evaluation, diagnosis, figures) and :mod:`lifelong.rooms.solve` (a skill that meets a
target). Use it as a context manager, or call :meth:`Library.close`, to close its connections.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any, Concatenate, ParamSpec, TypeVar

from lifelong.agents.a2c import Budget
from lifelong.rooms.catalog import Catalog
from lifelong.rooms.composer import Composer
from lifelong.rooms.evaluator import Evaluator
from lifelong.rooms.solve import Check, Limits, Solution, Solver
from lifelong.rooms.store import Store
from lifelong.rooms.training import Trainer

P = ParamSpec("P")
R = TypeVar("R")


def _to(room: str, method: Callable[Concatenate[Any, P], R]) -> Callable[Concatenate[Library, P], R]:
    """``Library.<name>`` as ``method`` of the room attribute ``room``, with its signature and docstring."""

    @wraps(method)
    def delegated(self: Library, *args: P.args, **kwargs: P.kwargs) -> R:
        return method(getattr(self, room), *args, **kwargs)

    return delegated


class Library:
    """A knowledge base of tasks and skills. ``db`` is a path or SQLAlchemy URL (default ``$LIFELONG_DB`` or
    ``./skills.db``)."""

    def __init__(self, db: str | None = None) -> None:
        self.store = Store(db)
        self.catalog = Catalog(self.store)
        self.trainer = Trainer(self.store, self.catalog)
        self.evaluator = Evaluator(self.store, self.catalog)
        self.composer = Composer(self.store, self.catalog, self.trainer, self.evaluator)

    def close(self) -> None:
        """Close the knowledge base's connections (a later call opens them again)."""
        self.store.close()

    def __enter__(self) -> Library:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def checkpoint_dir(self) -> Path:
        return self.store.checkpoint_dir

    # --- tasks ----------------------------------------------------------------------------------------------
    add_task = _to("catalog", Catalog.add)
    add_task_file = _to("catalog", Catalog.add_file)
    define_task = _to("catalog", Catalog.define)
    add_builtin_tasks = _to("catalog", Catalog.add_builtin)
    task = _to("catalog", Catalog.task)
    tasks = _to("catalog", Catalog.tasks)
    task_info = _to("catalog", Catalog.info)

    # --- training -------------------------------------------------------------------------------------------
    train = _to("trainer", Trainer.train)
    same_runs = _to("trainer", Trainer.same_runs)
    train_many = _to("trainer", Trainer.train_many)
    train_tagged = _to("trainer", Trainer.train_tagged)
    missing_primitives = _to("trainer", Trainer.missing_primitives)
    fine_tune = _to("trainer", Trainer.fine_tune)
    fine_tune_many = _to("trainer", Trainer.fine_tune_many)

    # --- composition ----------------------------------------------------------------------------------------
    compose = _to("composer", Composer.compose)
    compose_skills = _to("composer", Composer.compose_skills)
    compose_many = _to("composer", Composer.compose_many)

    # --- solving --------------------------------------------------------------------------------------------
    def solver(self, check: Check = Check(), limits: Limits = Limits(), executor: str = "process",
               workers: int | None = None) -> Solver:
        """A solver over this library: the rooms it needs, and how it checks and what it may spend."""
        return Solver(self.store, self.trainer, self.composer, self.evaluator, check, limits, executor, workers)

    def solve(self, task: str, target: float | None = None, target_reward: float | None = None,
              check: Check = Check(), limits: Limits = Limits(), seed: int = 0, executor: str = "process",
              workers: int | None = None, constituent_budget: Budget = Budget(20, 5000)) -> Solution:
        """A skill of ``task`` that meets the target, as cheaply as the library allows
        (:meth:`lifelong.rooms.solve.Solver.solve_task` says how)."""
        solver = self.solver(check, limits, executor, workers)
        return solver.solve_task(task, target, target_reward, seed, constituent_budget)

    # --- evaluation and figures -----------------------------------------------------------------------------
    evaluate = _to("evaluator", Evaluator.evaluate)
    evaluate_random = _to("evaluator", Evaluator.evaluate_random)
    stored_evaluation = _to("evaluator", Evaluator.stored_evaluation)
    store_evaluation = _to("evaluator", Evaluator.store_evaluation)
    diagnose = _to("evaluator", Evaluator.diagnose)
    plot_curves = _to("evaluator", Evaluator.plot_curves)
    trajectory_png = _to("evaluator", Evaluator.trajectory_png)

    # --- skills, bundles and the report ---------------------------------------------------------------------
    skill = _to("catalog", Catalog.skill)
    skill_reference = _to("store", Store.skill_reference)
    skill_id_by_tag = _to("store", Store.skill_id_by_tag)
    latest_skill_id = _to("store", Store.latest_skill_id)
    training_curve = _to("store", Store.training_curve)
    policy = _to("store", Store.policy)
    skill_info = _to("store", Store.skill_info)
    export_skills = _to("store", Store.export_bundle)
    import_skills = _to("store", Store.import_bundle)
    report = _to("catalog", Catalog.report)
