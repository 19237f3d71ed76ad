"""lifelong: train primitive robot skills once, keep them in a knowledge base, compose them for compound tasks.

Names are imported on first use (PEP 562), so ``import lifelong`` and ``lifelong --help`` stay fast; torch,
numba and SQLAlchemy load when something needs them.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.metadata
import importlib.util
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

# One BLAS thread per process, set before numpy loads: parallelism comes from processes, the networks are small,
# and a process whose OpenBLAS pool has started can deadlock the workers it forks (an experiment on the Burger,
# whose 64x64 networks are the first large enough to start that pool, hung so). A value set by the user stays.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
# torch's kernels without CPU-specific SIMD builds, and MKL's CPU-independent code path, set before torch loads:
# the value-based operators distill with torch, and a seed must give the same skill on every CPU (the learner
# and the simulator need no switch: their kernels are fixed-order numba, docs/reproducibility.md).
PORTABLE_KERNELS = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}
PORTABLE_KERNELS_SET = tuple(k for k in PORTABLE_KERNELS if k not in os.environ)
"""The variables above that this import set (a user's own value stays): ``lifelong bench`` unsets them for
Stable-Baselines3, whose speed is measured with torch's kernels for this CPU."""
for _variable, _value in PORTABLE_KERNELS.items():
    os.environ.setdefault(_variable, _value)

try:
    __version__ = importlib.metadata.version("lifelong")
except importlib.metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

_EXPORTS = {
    "A2C": "lifelong.agents.a2c", "A2CConfig": "lifelong.agents.config", "Budget": "lifelong.agents.config",
    "TrainResult": "lifelong.agents.config",
    "PPO": "lifelong.agents.ppo", "PPOConfig": "lifelong.agents.config",
    "LEARNERS": "lifelong.agents.learners", "register_learner": "lifelong.agents.learners",
    "learner_config": "lifelong.agents.learners",
    "NetworkSpec": "lifelong.agents.spec",
    "OPERATORS": "lifelong.composition", "Constituent": "lifelong.composition", "Operator": "lifelong.composition",
    "compose": "lifelong.composition", "method_1": "lifelong.composition", "method_2": "lifelong.composition",
    "register_operator": "lifelong.composition",
    "InputError": "lifelong.errors", "Interrupted": "lifelong.errors", "LifelongError": "lifelong.errors",
    "TrainingFailed": "lifelong.errors",
    "Library": "lifelong.library",
    "Check": "lifelong.rooms.solve", "Limits": "lifelong.rooms.solve", "Solution": "lifelong.rooms.solve",
    "load_plugins": "lifelong.plugins", "plugin_names": "lifelong.plugins",
    "FineTuneRun": "lifelong.rooms.training", "TrainRun": "lifelong.rooms.training",
    "FineTuning": "lifelong.rooms.training", "FEW_ROBOTS": "lifelong.rooms.training",
    "TaskSpec": "lifelong.tasks", "builtin_tasks": "lifelong.tasks", "conjunction": "lifelong.tasks",
    "disjunction": "lifelong.tasks", "primitive": "lifelong.tasks", "register_reward": "lifelong.tasks",
    "StatefulReward": "lifelong.rewards",
    "Feature": "lifelong.arenas.features", "Sensor": "lifelong.arenas.features",
    "register_sensor": "lifelong.arenas.sensor_plugins",
    "Readings": "lifelong.arenas.world", "Facts": "lifelong.arenas.world", "register_arena": "lifelong.arenas.spec",
    "register_robot": "lifelong.arenas.robot_files", "register_profile": "lifelong.profiles",
    "Profile": "lifelong.profiles", "profile": "lifelong.profiles", "load_robot": "lifelong.arenas.robot_files",
    "RobotSpec": "lifelong.arenas.robot_files", "RobotReadings": "lifelong.arenas.robot_world",
    "robot_defaults": "lifelong.agents.learners",
}
_MODULES = {"bench": "lifelong.tools.bench", "demo": "lifelong.tools.demo", "experiments": "lifelong.experiments"}
__all__ = ["A2C", "A2CConfig", "Budget", "Check", "Constituent", "FEW_ROBOTS", "Facts", "Feature", "FineTuneRun",
           "FineTuning", "InputError", "Interrupted", "LEARNERS", "Library", "LifelongError", "Limits",
           "NetworkSpec", "OPERATORS", "Operator", "PPO", "PPOConfig", "Profile", "Readings", "RobotReadings",
           "RobotSpec",
           "Sensor", "Solution",
           "StatefulReward", "TaskSpec", "TrainResult", "TrainRun", "TrainingFailed", "bench", "builtin_tasks",
           "compose", "conjunction", "demo", "disjunction", "experiments", "learner_config", "load_plugins",
           "load_robot", "method_1", "method_2",
           "plugin_names", "primitive", "profile", "register_arena", "register_learner", "register_operator",
           "register_profile", "register_reward",
           "register_robot", "register_sensor", "robot_defaults", "__version__"]


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return importlib.import_module(_MODULES[name])
    if name not in _EXPORTS:
        raise AttributeError(f"module 'lifelong' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__


def _register_environments() -> None:
    """``gym.make("lifelong/<Arena>-v0")`` works after ``import lifelong``. The ids point at entry-point strings
    and the arena names are the built-in TOML files, so registering loads neither the simulator nor numba."""
    import gymnasium as gym

    spec = importlib.util.find_spec("lifelong.arenas")
    folder = Path(next(iter(spec.submodule_search_locations))) / "data"
    for arena in sorted(p.stem for p in folder.glob("*.toml")):
        ident = f"lifelong/{arena}-v0"
        if ident not in gym.registry:
            gym.register(id=ident, entry_point="lifelong.arenas.env:EPuckEnv", kwargs={"arena": arena},
                         vector_entry_point="lifelong.arenas.env:EPuckVectorEnv")


class _AfterGymnasium(importlib.abc.MetaPathFinder):
    """Registers the environments as soon as Gymnasium is imported, by whoever imports it, so that ``import
    lifelong`` does not import it (0.2 s that every CLI command paid, most of which never step a world)."""

    def find_spec(self, name, path, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module

        def exec_module(module) -> None:
            run(module)
            _register_environments()

        spec.loader.exec_module = exec_module
        return spec


if "gymnasium" in sys.modules:
    _register_environments()
else:
    sys.meta_path.insert(0, _AfterGymnasium())


if TYPE_CHECKING:
    from lifelong import experiments
    from lifelong.agents.a2c import A2C
    from lifelong.agents.config import A2CConfig, Budget, PPOConfig, TrainResult
    from lifelong.agents.learners import LEARNERS, learner_config, register_learner, robot_defaults
    from lifelong.agents.ppo import PPO
    from lifelong.agents.spec import NetworkSpec
    from lifelong.arenas.features import Feature, Sensor
    from lifelong.arenas.robot_files import RobotSpec, load_robot, register_robot
    from lifelong.arenas.robot_world import RobotReadings
    from lifelong.arenas.sensor_plugins import register_sensor
    from lifelong.arenas.spec import register_arena
    from lifelong.arenas.world import Facts, Readings
    from lifelong.composition import OPERATORS, Constituent, Operator, compose, method_1, method_2, register_operator
    from lifelong.errors import InputError, Interrupted, LifelongError, TrainingFailed
    from lifelong.library import Library
    from lifelong.plugins import load_plugins, plugin_names
    from lifelong.profiles import Profile, profile, register_profile
    from lifelong.rewards import StatefulReward
    from lifelong.rooms.solve import Check, Limits, Solution
    from lifelong.rooms.training import FEW_ROBOTS, FineTuneRun, FineTuning, TrainRun
    from lifelong.tasks import TaskSpec, builtin_tasks, conjunction, disjunction, primitive, register_reward
    from lifelong.tools import bench, demo
