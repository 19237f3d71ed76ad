"""The learner seam: which class trains a skill is data, named by its configuration's ``learner``.

A learner is a class built as ``Learner(reward_fn, arena, features, config, seed, init)`` whose
``learn(budget, callback=, checkpoint=, logger=, stop=)`` returns a :class:`~lifelong.agents.config.TrainResult`,
with a frozen-dataclass configuration (a subclass of :class:`~lifelong.agents.config.A2CConfig`, naming the
learner in its ``learner`` class variable). A2C is the first, PPO the second; :func:`register_learner` adds one
(docs/api.md states the learner contract, with REINFORCE as an example that is no A2C), and ``lifelong train
--learner NAME`` and the scheduler's jobs take it by name.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Protocol

from lifelong.agents.config import A2CConfig, Budget, PPOConfig, TrainResult
from lifelong.errors import InputError

if TYPE_CHECKING:
    from lifelong.agents.config import ProgressCallback


class Learner(Protocol):
    def learn(self, budget: Budget, callback: ProgressCallback | None = None, checkpoint=None, logger=None,
              stop=None) -> TrainResult: ...


@dataclass(frozen=True)
class LearnerEntry:
    name: str
    source: type | str
    """The learner class, or where it is (``module:Class``) for a built-in one: torch loads when it trains."""
    config: type[A2CConfig]

    @property
    def learner(self) -> type:
        if isinstance(self.source, type):
            return self.source
        module, _, name = self.source.partition(":")
        return getattr(importlib.import_module(module), name)


LEARNERS: dict[str, LearnerEntry] = {}


def register_learner(learner: type, config: type[A2CConfig]) -> LearnerEntry:
    """Make ``learner`` trainable by name: ``config.learner``, which a new name must not take from another."""
    if not (isinstance(config, type) and issubclass(config, A2CConfig)):
        raise InputError("a learner's configuration must be a dataclass subclassing lifelong.A2CConfig")
    name = config.learner
    if name in LEARNERS and LEARNERS[name].source is not learner and LEARNERS[name].learner is not learner:
        raise InputError(f"a learner named {name!r} is already registered; give the configuration another "
                         "`learner` name")
    LEARNERS[name] = LearnerEntry(name, learner, config)
    return LEARNERS[name]


def learner_named(name: str) -> LearnerEntry:
    if name not in LEARNERS:
        raise InputError(f"unknown learner {name!r}: choose one of {', '.join(LEARNERS)}, or load the plugin that "
                         "registers it (--plugin MODULE, $LIFELONG_PLUGINS, or an installed package's entry point; "
                         "lifelong.register_learner)")
    return LEARNERS[name]


def learner_config(name: str, **changes) -> A2CConfig:
    """Learner ``name``'s default configuration with ``changes`` (None leaves a field at its default)."""
    entry = learner_named(name)
    return entry.config(**{k: v for k, v in changes.items() if v is not None})


def learner_for(config: A2CConfig) -> type:
    """The class that trains with ``config``."""
    return learner_named(config.learner).learner


def config_from_stored(record: dict) -> A2CConfig:
    """A stored skill's configuration (``A2CConfig.stored()``); one without a learner name is A2C's, as every
    skill stored before PPO existed."""
    record = dict(record)
    entry = learner_named(record.pop("learner", "a2c"))
    known = {f.name for f in fields(entry.config)}
    unknown = sorted(set(record) - known)
    if unknown:
        raise InputError(f"a stored {entry.name} configuration has fields this version does not know: "
                         f"{', '.join(unknown)}")
    if isinstance(record.get("hidden"), list):
        record["hidden"] = tuple(record["hidden"])
    return entry.config(**record)


LEARNERS["a2c"] = LearnerEntry("a2c", "lifelong.agents.a2c:A2C", A2CConfig)
LEARNERS["ppo"] = LearnerEntry("ppo", "lifelong.agents.ppo:PPO", PPOConfig)


def robot_defaults(robot: str | None, learner: str | None = None, **changes) -> A2CConfig:
    """The configuration a skill of ``robot`` trains with unless told otherwise: its profile's learner and
    network (:mod:`lifelong.profiles`; the e-puck: the paper's A2C; the Burger and a robot without a profile:
    PPO with two hidden layers of 64, since A2C's paper settings diverge on a Gaussian head: its learning rate of
    0.01 blows the log-std up within 50,000 steps). ``learner`` and ``changes`` override."""
    from lifelong.profiles import profile

    own = profile(robot)
    name = learner or own.learner
    defaults = {} if own.hidden == "learner" else {"hidden": own.hidden}
    return learner_config(name, **(defaults | {k: v for k, v in changes.items() if v is not None}))
