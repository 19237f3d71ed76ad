"""Task definitions: primitives (a reward, features, arenas) and compounds of primitives: ANDs and ORs.

A :class:`TaskSpec` is self-contained: it carries its arenas as full definitions and, for a compound, its
constituents' specs, so a job can rebuild the task in a fresh process from the spec alone. Rewards are
referenced by ``module:function`` and resolve only to functions registered through :func:`register_reward`
or declared by an installed package under the ``lifelong.rewards`` entry-point group: a knowledge base from
elsewhere cannot make the library call an arbitrary callable.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_serializer, model_validator

from lifelong import rewards as builtin_rewards
from lifelong.arenas.errors import ArenaError
from lifelong.arenas.robot_files import EPUCK
from lifelong.arenas.spec import ArenaSpec, arena_from_dict, arena_to_dict, load_arena
from lifelong.errors import InputError, raised
from lifelong.representation import canonical, validate_features
from lifelong.rewards import StatefulReward

if TYPE_CHECKING:
    from lifelong.arenas.world import Readings

RewardFunction = Callable[["Readings"], np.ndarray]
RewardSource = RewardFunction | type[StatefulReward]
"""What is registered: a function of the readings, or a :class:`StatefulReward` class (one instance per env)."""
_REWARDS: dict[str, RewardSource] = {}


MOVED_REWARD_MODULES = {"lifelong.burger": "lifelong.profiles.burger",
                        "lifelong.kind_tasks": "lifelong.profiles.epuck_kinds"}
"""Modules whose rewards moved when the core became packages: a knowledge base or a bundle written before names
the old module, and its reference reads as the new one."""


def current_ref(ref: str) -> str:
    """``ref`` with a moved module's old name replaced by its new one (:data:`MOVED_REWARD_MODULES`)."""
    module, sep, name = ref.partition(":")
    return MOVED_REWARD_MODULES.get(module, module) + sep + name


def reward_ref(fn: Callable) -> str:
    """The ``module:function`` (or ``module:Class``) reference of a reward."""
    return f"{fn.__module__}:{fn.__qualname__}"


def register_reward(fn: RewardSource, robot: str | None = None, probe: bool = True) -> str:
    """Allow ``fn`` as a task reward and return its reference. It must be a module-level function of batched
    :class:`lifelong.arenas.Readings` returning one finite number per robot, or a subclass of
    :class:`lifelong.StatefulReward` (the library builds one instance per environment). ``robot`` names the
    robot whose readings it takes (default the e-puck): it is checked once on that robot's readings, unless
    ``probe`` is false (built-in rewards that their tests run, registered when their tasks are first built)."""
    if isinstance(fn, type) and not issubclass(fn, StatefulReward):
        raise InputError(f"reward class {fn.__qualname__} must subclass lifelong.StatefulReward (reset(mask) and "
                         "__call__(readings)); a plain reward is a function")
    if not callable(fn):
        raise InputError(f"a reward must be a callable taking arenas.Readings, got {type(fn).__name__}")
    ref = reward_ref(fn)
    if _REWARDS.get(ref) is fn:  # registered before (a built-in task's reward, defined again): checked then
        return ref
    if fn.__module__ == "__main__":
        raise InputError(f"reward {fn.__qualname__} is defined in the script being run (__main__), so its reference "
                         f"{ref!r} would resolve in no other process: move it into a module of its own, import it "
                         "from there and register that")
    if probe:
        _check_reward_output(fn, ref, robot)
    _REWARDS[ref] = fn
    return ref


def make_reward(source: RewardSource) -> RewardFunction:
    """The callable an environment uses: the function itself, or a fresh instance of a stateful reward class."""
    return source() if isinstance(source, type) else source


def _check_reward_output(fn: RewardSource, ref: str, robot: str | None = None) -> None:
    """Run the reward once on plain readings of two robots, so that a broken one fails at registration."""
    robots = 2
    try:
        from lifelong.arenas.robot_world import probe_readings  # the simulator loads where a reward is probed

        readings = probe_readings(robot, robots)
    except Exception as exc:  # the world runs every registered sensor: one of them, not the reward, failed
        raise InputError(f"a registered sensor failed on a world of {robots} robots (while checking reward {ref} "
                         f"on its readings): {raised(exc)}") from None
    try:
        reward = make_reward(fn)
        if isinstance(reward, StatefulReward):
            reward.reset(np.ones(robots, dtype=bool))
            _check_state(reward, ref, robots)
        value = reward(readings)
        if isinstance(reward, StatefulReward):
            _check_state(reward, ref, robots)
    except InputError:
        raise
    except Exception as exc:  # a user's reward can raise anything; say where, in one line
        raise InputError(f"reward {ref} failed on plain readings of {robots} robots: {raised(exc)}") from None
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"reward {ref} must return one number per robot: {exc}") from None
    if out.shape != (robots,):
        raise InputError(f"reward {ref} must return an array of shape (robots,), got shape {out.shape}")
    if not np.isfinite(out).all():
        raise InputError(f"reward {ref} returned NaN or inf on a plain reading; rewards must be finite")


def _check_state(reward: StatefulReward, ref: str, robots: int) -> None:
    for key, value in reward.get_state().items():
        if value.ndim == 0 or value.shape[0] != robots:
            raise InputError(f"reward {ref}: state {key!r} has shape {value.shape} after reset({robots} robots); "
                             "a stateful reward keeps one row per robot, so give it shape (robots, ...)")


def resolve_reward(ref: str) -> RewardSource:
    """The registered function or class behind ``ref``; never imports an arbitrary callable."""
    ref = current_ref(ref)
    if ref in _REWARDS:
        return _REWARDS[ref]
    for ep in entry_points(group="lifelong.rewards"):
        if ep.value.replace(" ", "") == ref:
            fn = ep.load()
            _REWARDS[ref] = fn
            return fn
    module = ref.split(":")[0]
    raise InputError(f"reward {ref!r} is not registered: load the module that registers it (lifelong --plugin "
                     f"{module}, or LIFELONG_PLUGINS={module}; from Python, import it or call "
                     "lifelong.register_reward), or ship it under the 'lifelong.rewards' entry-point group "
                     "(docs/api.md)")


for _fn in (builtin_rewards.avoid_obstacles, builtin_rewards.follow_blue, builtin_rewards.avoid_black):
    register_reward(_fn, probe=False)  # their tests run them; a plugin's sensors are checked as plugins load


_TASK_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}")


COMPOUND_KINDS = ("and", "or")
"""A compound's reward per step is the mean of its constituents' (AND, the paper's) or their max (OR)."""

AND_REWARDS = ("mean", "min")
"""How an AND's reward per step combines its constituents': their mean (the paper's: a robot doing one of them
well earns part of the reward) or their min (Boolean task algebra's AND: no partial credit, it earns what its
worst-done constituent earns)."""


class TaskSpec(BaseModel):
    """A primitive task or an AND or OR of primitives, validated and self-contained."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str
    kind: Literal["primitive", "and", "or"]
    description: str = ""
    reward: str | None = None
    """``module:function`` of a primitive's reward; None for a compound (the mean of its constituents' for an
    AND, their max for an OR)."""
    features: tuple[str, ...]
    """Task-specific state vector (representation #2); a compound's is its constituents' union."""
    scaffold_arena: dict
    """Full definition of the arena the task trains in."""
    test_arena: dict
    """Full definition of the non-scaffolded arena."""
    constituents: tuple[TaskSpec, ...] = ()
    and_reward: Literal["mean", "min"] = "mean"
    """An AND's reward per step: the constituents' mean (the paper's) or min (:data:`AND_REWARDS`). Stored
    only where it is min, so every task stored before it keeps its definition to the byte."""

    @model_validator(mode="after")
    def _and_reward_on_an_and(self) -> TaskSpec:
        if self.and_reward != "mean" and self.kind != "and":
            raise ValueError(f"and_reward is an AND's (its reward: the constituents' mean or min), not a "
                             f"{self.kind}'s")
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        data = handler(self)
        if self.and_reward == "mean":
            data.pop("and_reward", None)
        return data

    @field_validator("reward")
    @classmethod
    def _moved(cls, reward: str | None) -> str | None:
        return None if reward is None else current_ref(reward)

    @field_validator("name")
    @classmethod
    def _name(cls, name: str) -> str:
        if not _TASK_NAME.fullmatch(name):
            raise ValueError("a task name starts with a letter and holds only letters, digits, '_', '.' and '-' "
                             "(at most 64 characters)")
        return name

    @property
    def compound(self) -> bool:
        """An AND or an OR (composed from constituents), not a primitive."""
        return self.kind in COMPOUND_KINDS

    @property
    def connective(self) -> str:
        """``AND`` or ``OR``, as the task is written (``p1 AND p3``)."""
        return self.kind.upper()

    @property
    def constituent_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.constituents)

    @property
    def robot(self) -> str:
        """The robot the task is for: its arenas' (the e-puck unless they name another)."""
        return self.scaffold_arena.get("robot") or EPUCK

    def arena(self, scaffolded: bool = True) -> ArenaSpec:
        return arena_from_dict(self.scaffold_arena if scaffolded else self.test_arena, f"task {self.name}")

    def resolve_arena(self, arena: str | Path | None = None) -> ArenaSpec:
        """``arena`` (a built-in name or .toml path) if given; else where the task is evaluated by default:
        a compound's test arena (Test_Arena_4, as in Table III), a primitive's scaffold."""
        if arena is None:
            return self.arena(scaffolded=self.kind == "primitive")
        try:
            return load_arena(arena)
        except ArenaError as exc:
            raise InputError(str(exc)) from None

    def reward_function(self) -> RewardFunction:
        """The batched reward, fresh for one environment; an AND's is the mean of its constituents' (paper,
        Section III) or, with ``and_reward = "min"``, their min (Boolean task algebra's AND), an OR's their max
        (Boolean task algebra's OR: satisfied when any constituent is)."""
        if self.kind == "primitive":
            return make_reward(resolve_reward(self.reward))
        parts = [c.reward_function() for c in self.constituents]
        if self.kind == "or":
            return OrReward(parts)
        return MinAndReward(parts) if self.and_reward == "min" else AndReward(parts)


class AndReward:
    """The mean of the constituents' rewards; it resets, saves and restores the memory of those that have one."""

    def __init__(self, parts: Sequence[RewardFunction]) -> None:
        self.parts = list(parts)
        self._stateful = [(i, p) for i, p in enumerate(self.parts) if isinstance(p, StatefulReward)]

    def __call__(self, readings: Readings) -> np.ndarray:
        return sum(p(readings) for p in self.parts) / len(self.parts)

    def reset(self, mask: np.ndarray) -> None:
        for _, part in self._stateful:
            part.reset(mask)

    def get_state(self) -> dict[str, np.ndarray]:
        return {f"{i}.{k}": v for i, p in self._stateful for k, v in p.get_state().items()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for i, part in self._stateful:
            part.set_state({k.split(".", 1)[1]: v for k, v in state.items() if k.split(".", 1)[0] == str(i)})


class OrReward(AndReward):
    """The max of the constituents' rewards, per robot and step (every constituent's memory still advances)."""

    def __call__(self, readings: Readings) -> np.ndarray:
        return np.max([p(readings) for p in self.parts], axis=0)


class MinAndReward(AndReward):
    """An AND with no partial credit: the min of the constituents' rewards, per robot and step (every
    constituent's memory still advances)."""

    def __call__(self, readings: Readings) -> np.ndarray:
        return np.min([p(readings) for p in self.parts], axis=0)


def _arena_dict(arena: str | Path | ArenaSpec | dict) -> dict:
    try:
        if isinstance(arena, dict):
            return arena_to_dict(arena_from_dict(arena))
        return arena_to_dict(arena if isinstance(arena, ArenaSpec) else load_arena(arena))
    except ArenaError as exc:
        raise InputError(str(exc)) from None


def primitive(name: str, reward: str | RewardFunction, features: Sequence[str], arena: str | Path | ArenaSpec,
              test_arena: str | Path | ArenaSpec | None = None, description: str = "") -> TaskSpec:
    """Define a primitive task: its reward, its task-specific features and its scaffolded arena, tested in
    ``test_arena`` (None: its robot's profile's, :mod:`lifelong.profiles`). Every problem with them is reported
    at once."""
    problems: list[str] = []

    def checked(make: Callable):
        try:
            return make()
        except InputError as exc:
            problems.append(str(exc))

    scaffold = checked(lambda: _arena_dict(arena))
    robot = (scaffold or {}).get("robot") or EPUCK
    test = checked(lambda: _arena_dict(test_arena if test_arena is not None else _profile_arena(robot, "test_arena")))
    if scaffold is not None and test is not None and (test.get("robot") or EPUCK) != robot:
        problems.append(f"the test arena {test['name']} is for the {test.get('robot') or EPUCK} but the arena "
                        f"{scaffold['name']} for the {robot}: a task's arenas are for one robot")

    def reward_ref_of() -> str:
        ref = register_reward(reward, robot) if callable(reward) else reward
        if not isinstance(ref, str):
            raise InputError(f"reward must be a function or a 'module:function' reference, got "
                             f"{type(reward).__name__}")
        resolve_reward(ref)
        return ref

    fields = {"reward": checked(reward_ref_of), "features": checked(lambda: validate_features(features, robot)),
              "scaffold_arena": scaffold, "test_arena": test}
    if problems:
        raise InputError("; ".join(problems))
    return _make(name=name, kind="primitive", description=description, **fields)


def conjunction(name: str, parts: Sequence[TaskSpec], arena: str | Path | ArenaSpec | None = None,
                description: str = "", test_arena: str | Path | ArenaSpec | None = None,
                and_reward: str = "mean") -> TaskSpec:
    """Define ``part_1 AND part_2 AND ...``, trained in ``arena`` and tested in ``test_arena``; its reward per
    step is the parts' mean, or with ``and_reward="min"`` their min (:data:`AND_REWARDS`). Nested ANDs of the
    same reward flatten; identity is the set of primitives and the reward."""
    return compound("and", name, parts, arena, description, test_arena, and_reward)


def disjunction(name: str, parts: Sequence[TaskSpec], arena: str | Path | ArenaSpec | None = None,
                description: str = "", test_arena: str | Path | ArenaSpec | None = None) -> TaskSpec:
    """Define ``part_1 OR part_2 OR ...`` (its reward per step: the constituents' max), trained in ``arena`` and
    tested in ``test_arena``. Nested ORs flatten; identity is the set of primitives."""
    return compound("or", name, parts, arena, description, test_arena)


def compound(kind: str, name: str, parts: Sequence[TaskSpec], arena: str | Path | ArenaSpec | None = None,
             description: str = "", test_arena: str | Path | ArenaSpec | None = None,
             and_reward: str = "mean") -> TaskSpec:
    """An AND or OR (``kind``) of ``parts``; :func:`conjunction` and :func:`disjunction` say more."""
    word = kind.upper()
    if and_reward not in AND_REWARDS:
        raise InputError(f"task {name}: and_reward must be mean (the constituents' mean, the paper's) or min (no "
                         f"partial credit), got {and_reward!r}")
    if and_reward != "mean" and kind != "and":
        raise InputError(f"task {name}: and_reward is an AND's; an {word}'s reward is its constituents' max")
    flat: dict[str, TaskSpec] = {}
    for part in parts:
        if part.compound and part.kind != kind:
            raise InputError(f"task {name}: {part.name} is an {part.connective}, and an {word} is built on "
                             f"primitives (or on {word}s, which flatten); define the {word} over primitives")
        if part.compound and part.and_reward != and_reward:
            raise InputError(f"task {name}: {part.name} is an AND by its constituents' {part.and_reward}, and this "
                             f"one by their {and_reward}; define it over primitives")
        for p in (part.constituents if part.kind == kind else (part,)):
            flat[p.name] = p
    if len(parts) != len({p.name for p in parts}):
        raise InputError(f"task {name}: an {word} cannot repeat a task ({', '.join(p.name for p in parts)})")
    if len(flat) < 2:
        raise InputError(f"task {name}: an {word} needs at least two distinct primitives, got {', '.join(flat)}")
    constituents = tuple(flat[k] for k in sorted(flat))
    robots = sorted({c.robot for c in constituents})
    if len(robots) > 1:
        raise InputError(f"task {name}: an {word} of tasks of different robots ({', '.join(robots)}) cannot be "
                         "done by one robot; compose tasks of one robot")
    # a compound trains where it is meant to be done (the paper's C1-C4 train in their test arenas): unless told,
    # its robot's profile's compound arena, else where its constituents are tested; it is tested in its profile's
    # test arena, else there too
    from lifelong.profiles import profile

    own = profile(robots[0])
    arena = arena if arena is not None else own.compound_arena or constituents[0].test_arena
    test_arena = test_arena if test_arena is not None else own.test_arena or constituents[0].test_arena
    training = _arena_dict(arena)
    for which, definition in (("arena", training), ("test arena", _arena_dict(test_arena))):
        if (definition.get("robot") or EPUCK) != robots[0]:
            raise InputError(f"task {name}: its {which} {definition['name']} is for the "
                             f"{definition.get('robot') or EPUCK}, its constituents for the {robots[0]}")
    by_min = " (by their min)" if and_reward == "min" else ""
    return _make(name=name, kind=kind, description=description or f" {word} ".join(flat) + by_min,
                 features=canonical(f for c in constituents for f in c.features), scaffold_arena=training,
                 test_arena=_arena_dict(test_arena), constituents=constituents, and_reward=and_reward)


def _make(**fields) -> TaskSpec:
    try:
        return TaskSpec(**fields)
    except ValueError as exc:
        raise InputError(f"task {fields.get('name')!r}: {_problems(exc)}") from None


def _problems(exc: ValueError) -> str:
    """A validation error in one line, ``field: message; ...`` (pydantic's own form spans several lines)."""
    errors = exc.errors() if hasattr(exc, "errors") else [{"loc": (), "msg": str(exc)}]
    return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'file'}: {e['msg'].removeprefix('Value error, ')}"
                     for e in errors)


class TaskFile(BaseModel):
    """A task written as TOML: a primitive (``reward``, ``features``, ``arena``), an AND (``and``) or an OR
    (``or``)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False)

    name: str
    """The task's name (a letter, then letters, digits, `_`, `.`, `-`; at most 64)."""
    description: str = ""
    """One line for people."""
    reward: str | None = None
    """A primitive's reward: `module:function` (or `module:Class`) of a registered reward."""
    features: list[str] = []
    """A primitive's task-specific features (representation #2), by name."""
    arena: str | None = None
    """Built-in arena name, or a .toml path (relative to the task file)."""
    test_arena: str | None = None
    """Where the task is tested: a built-in name or a .toml path (relative to the task file); default its
    robot's profile's (the e-puck's: Test_Arena_4)."""
    and_: list[str] = Field(default=[], alias="and")
    """An AND's constituents, by name (each already known); give `and` or `or`, not both."""
    or_: list[str] = Field(default=[], alias="or")
    """An OR's constituents, by name: its reward per step is their max."""
    and_reward: str = "mean"
    """An AND's reward per step: `mean` of its constituents' (the paper's) or `min` (no partial credit)."""


M = TypeVar("M", bound=BaseModel)


def read_toml(path: Path, model: type[M], what: str) -> M:
    """A TOML file users write (a task, a stream, a limit), validated by ``model``. Every error names the file,
    and the field where there is one; several schema errors are reported together."""
    import tomllib

    try:
        return model.model_validate(tomllib.loads(path.read_text()))
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a {what} (it is not UTF-8 text; a {what} is a TOML file)") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read this {what} ({exc.strerror or type(exc).__name__})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    except ValueError as exc:
        raise InputError(f"{path}: {_problems(exc)}") from None


def task_from_file(path: str | Path, lookup: Callable[[str], TaskSpec]) -> TaskSpec:
    """Read a task file; ``lookup`` resolves the names an AND is built on. Every error names the file, and the
    field where there is one; a file with several schema errors reports them all."""
    path = Path(path)
    data = read_toml(path, TaskFile, "task file")

    def arena(ref: str | None) -> str | Path | None:
        if ref is None:
            return None
        local = path.parent / ref
        return local if ref.endswith(".toml") and local.exists() else ref

    try:
        if data.and_ and data.or_:
            raise InputError("a task is an AND or an OR: give 'and' or 'or', not both")
        if data.and_ or data.or_:
            kind, names = ("and", data.and_) if data.and_ else ("or", data.or_)
            return compound(kind, data.name, [lookup(n) for n in constituent_names(data.name, names, kind)],
                            arena(data.arena), data.description, arena(data.test_arena),
                            data.and_reward)
        if data.and_reward != "mean":
            raise InputError("and_reward is an AND's: give 'and' with it")
        if not (data.reward and data.features and data.arena):
            raise InputError("a primitive needs reward, features and arena (or give 'and' or 'or' for a compound)")
        return primitive(data.name, data.reward, data.features, arena(data.arena), arena(data.test_arena),
                         data.description)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def _profile_arena(robot: str, key: str) -> str:
    """The arena a robot's profile names under ``key``, or an error that says to give one."""
    from lifelong.profiles import profile

    name = getattr(profile(robot), key)
    if name is None:
        raise InputError(f"the {robot}'s profile names no {key.replace('_', ' ')}: give the task one (test_arena = "
                         f"\"NAME\" in a task file, --test-arena on the command line), or give the robot a profile "
                         "that names it (lifelong.register_profile, docs/extending.md)")
    return name


def constituent_names(name: str, parts: Sequence[str], kind: str = "and") -> list[str]:
    """The names an AND or OR task ``name`` is built on, refusing one that names the task itself."""
    if name in parts:
        raise InputError(f"task {name} cannot be built on itself: an {kind.upper()} names other, existing tasks")
    return list(parts)


def builtin_tasks(robot: str = EPUCK) -> dict[str, TaskSpec]:
    """A robot's built-in tasks, by name, from its profile (:mod:`lifelong.profiles`): the e-puck's are the
    paper's Table I (p1-p3 with their scaffolds, C1-C4 in the arenas they train in), the Burger's b1-b6 and
    B1-B7."""
    from lifelong.profiles import profile

    return profile(robot).builtin_tasks()


def every_builtin_task() -> dict[str, TaskSpec]:
    """The built-in tasks of every robot with a built-in or registered profile, by name (their names never
    clash)."""
    from lifelong.profiles import every_profile

    tasks: dict[str, TaskSpec] = {}
    for p in every_profile():
        tasks |= p.builtin_tasks()
    return tasks
