"""Robot profiles: what a robot brings beyond its robot file, as data.

A robot file (:mod:`lifelong.arenas.robot_files`) says what the robot *is*: body, drive, actions, sensors. Its
profile says how the library *works with it*: the learner and network its skills train with by default, how
they fine-tune, where its tasks are tested, the suffix its experiments' runs are named with, its built-in tasks
and the tasks its experiments run on. The e-puck's and the Burger's are TOML files in ``profiles/data``; a
robot of a user's own gets one by :func:`register_profile` (a plugin calls it, next to ``register_robot``), or
else the defaults of :class:`Profile` (PPO on two hidden layers of 64, the learner's own fine-tuning, no
built-in tasks).

No module outside a profile compares a robot's name (a test greps for it): it asks the robot's profile.
"""

from __future__ import annotations

import functools
import importlib
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveInt, field_validator, model_validator

from lifelong.errors import InputError

if TYPE_CHECKING:
    from lifelong.tasks import TaskSpec

_REF = r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class FineTuningDefaults(_Strict):
    """How a skill of this robot is fine-tuned unless told otherwise; a field left out keeps the skill's own."""

    robots: PositiveInt | None = None
    """Robots per update while fine-tuning (the e-puck: 4)."""
    learning_rate: float | None = Field(default=None, gt=0.0)
    """The fine-tuning's learning rate (the e-puck: 0.005, measured for its A2C skills)."""


class Suite(_Strict):
    """What the paper's experiments run on for this robot: three primitives and four compounds in C1-C4's
    pattern (1^3, 2^3, 1^2, 1^2^3), the built-in stream and limit files, and the operators fine-tuning starts
    from."""

    primitives: tuple[str, str, str]
    """Three primitives, by name (among the profile's tasks), as the paper's p1-p3."""
    compounds: tuple[str, str, str, str]
    """Four ANDs of them in C1-C4's pattern: 1^3, 2^3, 1^2, 1^2^3."""
    stream: str
    """A built-in stream (``lifelong/data/NAME.stream.toml``) or a .toml path, relative to the profile file."""
    limit: str
    """A built-in limit file (``lifelong/data/NAME.limit.toml``) or a .toml path, relative to the profile file."""
    fine_tune_starts: tuple[str, ...] = ("1", "ensemble", "task-arithmetic", "product-of-experts")
    """The operators whose composed skills ``experiment finetune`` fine-tunes (those that suit its actions)."""
    kinds: bool = False
    """Whether ``experiment kinds`` has compounds of every kind for this robot (the e-puck's only, today)."""


class Profile(_Strict):
    """A robot's defaults (module docstring). Every field but ``robot`` has a default that suits a robot of a
    user's own."""

    robot: str = Field(min_length=1, max_length=64)
    """The robot file's ``name``."""
    description: str = ""
    """One line for people."""
    learner: str = "ppo"
    """The learner its skills train with unless told (``lifelong.LEARNERS``)."""
    hidden: tuple[PositiveInt, ...] | Literal["learner"] = (64, 64)
    """Hidden layers unless told; ``"learner"`` keeps the learner configuration's own (A2C's: the paper's one
    hidden layer of 32)."""
    fine_tuning: FineTuningDefaults = FineTuningDefaults()
    """How its skills fine-tune unless told (``[fine_tuning]``)."""
    test_arena: str | None = None
    """Where a task of this robot is tested unless it says (a built-in arena name); None: a task must say."""
    compound_arena: str | None = None
    """Where an AND or OR of this robot trains unless it says; None: where its constituents are tested."""
    tag_suffix: str | None = None
    """What an experiment's scale name gets for this robot's runs (``quick`` -> ``quick-<robot>``), so that
    every robot's runs share one knowledge base; None: ``-<robot>``. The e-puck's is empty."""
    tasks: str | None = Field(default=None, pattern=_REF)
    """``module:function`` returning the robot's built-in tasks by name; None: it has none."""
    suite: Suite | None = None
    """The experiments' tasks; None: the experiments refuse this robot, naming what it lacks."""

    @model_validator(mode="after")
    def _suite_has_a_test_arena(self) -> Profile:
        if self.suite is not None and self.test_arena is None:
            raise ValueError("suite: the experiments test compounds in the profile's test_arena; give one")
        return self

    @field_validator("learner")
    @classmethod
    def _learner(cls, name: str) -> str:
        return name.strip().lower()

    @property
    def suffix(self) -> str:
        return f"-{self.robot}" if self.tag_suffix is None else self.tag_suffix

    def builtin_tasks(self) -> dict[str, TaskSpec]:
        """The robot's built-in tasks (a fresh mapping each call; the specs are frozen)."""
        if self.tasks is None:
            return {}
        module, _, name = self.tasks.partition(":")
        return dict(getattr(importlib.import_module(module), name)())

    def experiment_suite(self) -> Suite:
        if self.suite is None:
            robots = " and the ".join(p.robot for p in builtin_profiles() if p.suite is not None)
            raise InputError(f"the experiments run on the {robots}, whose profiles name their tasks, not on the "
                             f"{self.robot}: give its profile a [suite] (docs/extending.md)")
        return self.suite


_REGISTERED: dict[str, Profile] = {}


def _folder():
    return resources.files("lifelong.profiles.data")


@functools.cache
def _builtin(robot: str) -> Profile | None:
    path = _folder().joinpath(f"{robot}.toml")
    return read_profile(Path(str(path))) if path.is_file() else None


def builtin_profiles() -> list[Profile]:
    return [_builtin(p.name[:-5]) for p in sorted(_folder().iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")]


def every_profile() -> list[Profile]:
    """The built-in profiles, then the registered ones."""
    return builtin_profiles() + [_REGISTERED[name] for name in sorted(_REGISTERED)]


def read_profile(path: Path) -> Profile:
    """A profile TOML file, validated; errors name the file and the key."""
    from lifelong.arenas import ArenaError
    from lifelong.arenas.files import parse_toml, read_text, validated

    try:
        spec = validated(Profile, parse_toml(read_text(path, "robot profile"), str(path)), str(path))
    except ArenaError as exc:
        raise InputError(str(exc)) from None
    if spec.suite is None:
        return spec
    beside = {key: str(path.parent / getattr(spec.suite, key)) for key in ("stream", "limit")
              if getattr(spec.suite, key).endswith(".toml") and not Path(getattr(spec.suite, key)).is_absolute()}
    return spec.model_copy(update={"suite": spec.suite.model_copy(update=beside)})


def profile(robot: str | None) -> Profile:
    """The profile of ``robot`` (None: the e-puck): registered, built-in, or the defaults for a robot of a
    user's own."""
    from lifelong.arenas.robot_files import EPUCK

    name = robot or EPUCK
    return _REGISTERED.get(name) or _builtin(name) or Profile(robot=name)


def register_profile(source: str | Path | Profile) -> Profile:
    """Give a robot of your own its defaults: a profile file (or :class:`Profile`) for a robot file registered
    with ``lifelong.register_robot``. Its test arena, compound arena and suite's tasks are checked here."""
    spec = source if isinstance(source, Profile) else read_profile(Path(source))
    where = f"{source}" if not isinstance(source, Profile) else f"the profile of {spec.robot}"
    if _builtin(spec.robot) is not None:
        raise InputError(f"{where}: robot: {spec.robot!r} has a built-in profile; give your robot another name")
    before = _REGISTERED.get(spec.robot)
    _REGISTERED[spec.robot] = spec  # its tasks are built with it: their test arenas default to its
    try:
        _check(spec, where)
    except BaseException:
        if before is None:
            del _REGISTERED[spec.robot]
        else:
            _REGISTERED[spec.robot] = before
        raise
    return spec


def _check(spec: Profile, where: str) -> None:
    from lifelong.arenas import ArenaError, load_arena

    for key in ("test_arena", "compound_arena"):
        name = getattr(spec, key)
        if name is None:
            continue
        try:
            arena = load_arena(name)
        except ArenaError as exc:
            raise InputError(f"{where}: {key}: {exc}") from None
        if arena.robot_name != spec.robot:
            raise InputError(f"{where}: {key}: arena {name} is for the {arena.robot_name}, not the {spec.robot}")
    if spec.suite is not None:
        known = spec.builtin_tasks()
        for key in ("primitives", "compounds"):
            unknown = [t for t in getattr(spec.suite, key) if t not in known]
            if unknown:
                raise InputError(f"{where}: suite.{key}: unknown task(s) {', '.join(unknown)}: the profile's "
                                 f"tasks ({spec.tasks or 'none'}) hold {', '.join(known) or 'none'}")
