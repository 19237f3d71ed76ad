"""lifelong: train primitive robot skills once, keep them in a knowledge base, compose them for compound tasks."""

from lifelong import experiments
from lifelong.agents.a2c import A2C, A2CConfig, Budget, TrainResult
from lifelong.bench import bench_env, bench_train
from lifelong.composition import Constituent, compose, method_1, method_2
from lifelong.errors import InputError, Interrupted, LifelongError, TrainingFailed
from lifelong.library import Library
from lifelong.tasks import TaskSpec, builtin_tasks, conjunction, primitive, register_reward

__all__ = ["A2C", "A2CConfig", "Budget", "Constituent", "InputError", "Interrupted", "Library", "LifelongError",
           "TaskSpec", "TrainResult", "TrainingFailed", "bench_env", "bench_train", "builtin_tasks", "compose",
           "conjunction", "experiments", "method_1", "method_2", "primitive", "register_reward"]
