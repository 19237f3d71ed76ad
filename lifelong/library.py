"""The public Python API: a skill library over a knowledge base.

``Library`` is a facade and nothing else: every method hands its call to the room that does the work, so the
logic lives, and is tested, in one place each. The rooms: :mod:`lifelong.rooms.store` (sessions, weights, tags,
evaluations, lineage), :mod:`lifelong.rooms.catalog` (tasks and the AND identity rule), :mod:`lifelong.rooms.training`
(runs, jobs, storing results), :mod:`lifelong.rooms.composer` (checks, calibration, composing in parallel),
:mod:`lifelong.rooms.evaluator` (evaluation, diagnosis, figures) and :mod:`lifelong.rooms.solve` (a skill that meets a
target). Use it as a context manager, or call :meth:`Library.close`, to close its connections.
"""

from __future__ import annotations

import importlib
from functools import cached_property, wraps
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lifelong.agents.config import Budget
from lifelong.rooms.catalog import Catalog
from lifelong.rooms.store import Store

if TYPE_CHECKING:
    from lifelong.rooms.composer import Composer
    from lifelong.rooms.evaluator import Evaluator
    from lifelong.rooms.solve import Check, Limits, Solution, Solver
    from lifelong.rooms.training import Trainer

ROOMS = {"store": ("lifelong.rooms.store", "Store"), "catalog": ("lifelong.rooms.catalog", "Catalog"),
         "trainer": ("lifelong.rooms.training", "Trainer"), "evaluator": ("lifelong.rooms.evaluator", "Evaluator"),
         "composer": ("lifelong.rooms.composer", "Composer")}
"""Each room attribute's class, by where it lives: a room's module (and the learner, the simulator and torch
behind it) loads when one of its methods is first reached, so ``lifelong report`` loads the store's alone."""


def _room_class(room: str) -> type:
    module, name = ROOMS[room]
    return getattr(importlib.import_module(module), name)


class _to:
    """``Library.<name>`` as the method ``name`` of the room attribute ``room``, with its signature and docstring
    (taken when first looked up, so that the room's module loads only then)."""

    def __init__(self, room: str, name: str) -> None:
        self.room, self.name = room, name

    def __set_name__(self, owner: type, attribute: str) -> None:
        self.attribute = attribute

    def __get__(self, instance: Library | None, owner: type | None = None) -> Any:
        method = getattr(_room_class(self.room), self.name)
        room = self.room

        @wraps(method)
        def delegated(library: Library, *args: Any, **kwargs: Any) -> Any:
            return method(getattr(library, room), *args, **kwargs)

        setattr(Library, self.attribute, delegated)  # the next lookup is a plain method
        return delegated if instance is None else delegated.__get__(instance, owner)


class Library:
    """A knowledge base of tasks and skills. ``db`` is a path or SQLAlchemy URL (default ``$LIFELONG_DB`` or
    ``./skills.db``)."""

    def __init__(self, db: str | None = None) -> None:
        self.store = Store(db)
        self.catalog = Catalog(self.store)

    @cached_property
    def trainer(self) -> Trainer:
        return _room_class("trainer")(self.store, self.catalog)

    @cached_property
    def evaluator(self) -> Evaluator:
        return _room_class("evaluator")(self.store, self.catalog)

    @cached_property
    def composer(self) -> Composer:
        return _room_class("composer")(self.store, self.catalog, self.trainer, self.evaluator)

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
    add_task = _to("catalog", "add")
    add_task_file = _to("catalog", "add_file")
    define_task = _to("catalog", "define")
    add_builtin_tasks = _to("catalog", "add_builtin")
    task = _to("catalog", "task")
    tasks = _to("catalog", "tasks")
    task_info = _to("catalog", "info")

    # --- training -------------------------------------------------------------------------------------------
    train = _to("trainer", "train")
    same_runs = _to("trainer", "same_runs")
    train_many = _to("trainer", "train_many")
    train_tagged = _to("trainer", "train_tagged")
    missing_primitives = _to("trainer", "missing_primitives")
    fine_tune = _to("trainer", "fine_tune")
    fine_tune_many = _to("trainer", "fine_tune_many")

    # --- composition ----------------------------------------------------------------------------------------
    compose = _to("composer", "compose")
    compose_skills = _to("composer", "compose_skills")
    compose_many = _to("composer", "compose_many")

    # --- solving --------------------------------------------------------------------------------------------
    def solver(self, check: Check | None = None, limits: Limits | None = None, executor: str = "process",
               workers: int | None = None) -> Solver:
        """A solver over this library: the rooms it needs, and how it checks and what it may spend (None: the
        defaults of :class:`~lifelong.rooms.solve.Check` and :class:`~lifelong.rooms.solve.Limits`)."""
        from lifelong.rooms.solve import Check, Limits, Solver

        return Solver(self.store, self.trainer, self.composer, self.evaluator, check or Check(), limits or Limits(),
                      executor, workers)

    def solve(self, task: str, target: float | None = None, target_reward: float | None = None,
              check: Check | None = None, limits: Limits | None = None, seed: int = 0, executor: str = "process",
              workers: int | None = None, constituent_budget: Budget = Budget(20, 5000)) -> Solution:
        """A skill of ``task`` that meets the target, as cheaply as the library allows
        (:meth:`lifelong.rooms.solve.Solver.solve_task` says how)."""
        solver = self.solver(check, limits, executor, workers)
        return solver.solve_task(task, target, target_reward, seed, constituent_budget)

    # --- evaluation and figures -----------------------------------------------------------------------------
    evaluate = _to("evaluator", "evaluate")
    evaluate_random = _to("evaluator", "evaluate_random")
    stored_evaluation = _to("evaluator", "stored_evaluation")
    store_evaluation = _to("evaluator", "store_evaluation")
    diagnose = _to("evaluator", "diagnose")
    plot_curves = _to("evaluator", "plot_curves")
    trajectory_png = _to("evaluator", "trajectory_png")

    # --- skills, bundles and the report ---------------------------------------------------------------------
    skill = _to("catalog", "skill")
    skill_reference = _to("store", "skill_reference")
    skill_id_by_tag = _to("store", "skill_id_by_tag")
    latest_skill_id = _to("store", "latest_skill_id")
    training_curve = _to("store", "training_curve")
    policy = _to("store", "policy")
    skill_info = _to("store", "skill_info")
    export_skills = _to("store", "export_bundle")
    import_skills = _to("store", "import_bundle")
    report = _to("catalog", "report")
