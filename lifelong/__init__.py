"""lifelong: train primitive robot skills once, keep them in a knowledge base, compose them for compound tasks.

Names are imported on first use (PEP 562), so ``import lifelong`` and ``lifelong --help`` stay fast; torch,
numba and SQLAlchemy load when something needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "A2C": "lifelong.agents.a2c", "A2CConfig": "lifelong.agents.a2c", "Budget": "lifelong.agents.a2c",
    "TrainResult": "lifelong.agents.a2c",
    "bench_db": "lifelong.bench", "bench_env": "lifelong.bench", "bench_eval": "lifelong.bench",
    "bench_train": "lifelong.bench",
    "Constituent": "lifelong.composition", "compose": "lifelong.composition", "method_1": "lifelong.composition",
    "method_2": "lifelong.composition",
    "InputError": "lifelong.errors", "Interrupted": "lifelong.errors", "LifelongError": "lifelong.errors",
    "TrainingFailed": "lifelong.errors",
    "Library": "lifelong.library",
    "TaskSpec": "lifelong.tasks", "builtin_tasks": "lifelong.tasks", "conjunction": "lifelong.tasks",
    "primitive": "lifelong.tasks", "register_reward": "lifelong.tasks",
}
_MODULES = ("experiments",)

__all__ = ["A2C", "A2CConfig", "Budget", "Constituent", "InputError", "Interrupted", "Library", "LifelongError",
           "TaskSpec", "TrainResult", "TrainingFailed", "bench_db", "bench_env", "bench_eval", "bench_train",
           "builtin_tasks", "compose", "conjunction", "experiments", "method_1", "method_2", "primitive",
           "register_reward"]


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return importlib.import_module(f"lifelong.{name}")
    if name not in _EXPORTS:
        raise AttributeError(f"module 'lifelong' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__


if TYPE_CHECKING:
    from lifelong import experiments
    from lifelong.agents.a2c import A2C, A2CConfig, Budget, TrainResult
    from lifelong.bench import bench_db, bench_env, bench_eval, bench_train
    from lifelong.composition import Constituent, compose, method_1, method_2
    from lifelong.errors import InputError, Interrupted, LifelongError, TrainingFailed
    from lifelong.library import Library
    from lifelong.tasks import TaskSpec, builtin_tasks, conjunction, primitive, register_reward
