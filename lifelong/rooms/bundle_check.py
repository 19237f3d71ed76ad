"""A bundle checked on its content before anything is stored: the manifest's sha256 proves the parts are the ones
it lists (integrity), never who wrote them or that they make sense, so every field is type-checked, every task
validated, the lineage resolved, and every weights blob loaded as safetensors with the shapes its network spec
and feature list call for and finite values. docs/cluster.md lists what is verified.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Literal

import torch
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from lifelong import skills_db
from lifelong.agents.learners import LEARNERS, config_from_stored
from lifelong.agents.spec import NetworkSpec, value
from lifelong.arenas.spec import arena_from_dict
from lifelong.errors import MAX_COUNT, MAX_SEED, InputError
from lifelong.tasks import TaskSpec

MAX_PARAMETERS = 50_000_000
"""The most parameters one network in a bundle may declare: its shapes are checked before anything is built
(a 20 KB bundle declaring ``hidden: 50000000`` took 3.5 GB to refuse), and the largest network the library
trains has about 10,000."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise ValueError("must be a finite number")
    return x


def _text(limit: int):
    """A string the knowledge base's column of ``limit`` characters holds, with no NUL (PostgreSQL refuses one)."""
    def check(text: str) -> str:
        if "\x00" in text:
            raise ValueError("holds a NUL character")
        return text
    return Annotated[StrictStr, Field(max_length=limit), AfterValidator(check)]


Finite = Annotated[StrictInt | StrictFloat, AfterValidator(_finite)]
NonNegative = Annotated[StrictInt | StrictFloat, AfterValidator(_finite), Field(ge=0)]
Seed = Annotated[StrictInt, Field(ge=0, le=MAX_SEED)]
Count = Annotated[StrictInt, Field(ge=1, le=MAX_COUNT)]
Ref = Annotated[StrictInt, Field(ge=-MAX_COUNT, le=MAX_COUNT)]
Name, Arena, Short, Tag, Machine = _text(64), _text(128), _text(32), _text(200), _text(128)


class BundleTask(_Strict):
    name: Name
    spec: dict
    constituents: list[Name]


class BundleInit(_Strict):
    ref: Ref
    features: list[Name]
    architecture: dict
    seed: Seed
    actor: StrictStr
    critic: StrictStr


class BundleRun(_Strict):
    episodes: Count
    steps_per_episode: Count
    episode_rewards: list[Finite]
    steps: Count | None = None
    wall_time: NonNegative | None = None
    package_version: Short | None = None
    machine: Machine | None = None


class BundleEvaluation(_Strict):
    task: Name | None
    arena: Arena
    trials: Count
    episodes: Count
    steps_per_episode: Count
    per_trial: list[list[Finite]]
    mean: Finite
    std: NonNegative
    seeds: list[Annotated[StrictInt, Field(ge=0, le=2**63)]] | None = None
    draws: Short | None = None
    purpose: Literal["test", "check"] | None = None

    @model_validator(mode="after")
    def _shape(self) -> BundleEvaluation:
        if len(self.per_trial) != self.trials or any(len(t) != self.episodes for t in self.per_trial):
            raise ValueError(f"per_trial must hold {self.trials} trials of {self.episodes} episode rewards each")
        if self.seeds is not None and len(self.seeds) != self.trials:
            raise ValueError(f"seeds must hold one seed a trial ({self.trials})")
        return self


Role = Literal["constituent", "fine-tuned-from"]


class BundleSkill(_Strict):
    ref: Ref
    task: Name
    origin: Literal["trained", "composed", "fine-tuned"]
    method: Short | None
    coefficients: list[Finite] | None
    fidelity: Finite | None = None
    representation: Literal[1, 2]
    features: list[Name]
    architecture: dict
    hyperparameters: dict
    seed: Seed | None
    arena: Arena
    tag: Tag | None
    init: Ref | None
    actor: StrictStr
    critic: StrictStr
    parents: list[Annotated[tuple[Ref, Role], Field(strict=False)]]
    """[parent ref, role] pairs (a JSON list each)."""
    run: BundleRun | None
    evaluations: list[BundleEvaluation]

    @model_validator(mode="after")
    def _origin_and_lineage(self) -> BundleSkill:
        """A skill's origin agrees with its lineage: trained from none, composed from constituents (by a method),
        fine-tuned from one start (with the run that did it)."""
        roles = [role for _, role in self.parents]
        if self.origin == "trained" and roles:
            raise ValueError("a trained skill has no parents, and this one lists some (a composed or fine-tuned "
                             "skill relabelled?)")
        if self.origin == "composed" and (not roles or set(roles) != {"constituent"} or self.method is None):
            raise ValueError("a composed skill names its method and is made from constituents only")
        if self.origin == "fine-tuned" and (roles != ["fine-tuned-from"] or self.run is None):
            raise ValueError("a fine-tuned skill has one start (fine-tuned-from) and the run that fine-tuned it")
        return self


def check_bundle(path: str | Path) -> None:
    """Refuse (InputError, the reason named) a bundle whose parts do not verify or whose content does not make
    sense; nothing is read into a knowledge base here."""
    try:
        files = skills_db.read_bundle(path)
    except skills_db.BundleError as exc:
        raise InputError(str(exc)) from None
    try:
        _check(files)
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: {_reason(exc)}; nothing was imported") from None


def _reason(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        e = exc.errors()[0]
        where, msg = ".".join(str(p) for p in e["loc"]), e["msg"].removeprefix("Value error, ")
        return f"{where}: {msg}" if where else msg
    return str(exc).strip("'\"")


def _records(files: dict[str, bytes], name: str) -> list:
    try:
        data = json.loads(files[name])
    except KeyError:
        raise ValueError(f"{name} is missing") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{name} is not JSON ({exc})") from None
    except RecursionError:
        raise ValueError(f"{name} is nested too deeply to be a bundle's records") from None
    if b"\\u0000" in files[name]:
        raise ValueError(f"{name} holds a NUL character, which no knowledge base stores")
    if not isinstance(data, list):
        raise ValueError(f"{name} must hold a list")
    return data


def _check(files: dict[str, bytes]) -> None:
    tasks = [BundleTask.model_validate(t) for t in _records(files, "tasks.json")]
    inits = [BundleInit.model_validate(i) for i in _records(files, "initializations.json")]
    skills = [BundleSkill.model_validate(k) for k in _records(files, "skills.json")]
    seen: set[str] = set()
    for t in tasks:
        try:
            spec = TaskSpec.model_validate(t.spec)
        except ValidationError as exc:
            raise ValueError(f"task {t.name!r} is not a valid task ({_reason(exc)})") from None
        if spec.name != t.name or list(spec.constituent_names) != t.constituents:
            raise ValueError(f"task {t.name!r}: its name or constituents disagree with its definition")
        for role, arena in (("scaffolded", spec.scaffold_arena), ("test", spec.test_arena)):
            try:
                arena_from_dict(arena, f"task {t.name!r}'s {role} arena")
            except ValueError as exc:
                raise ValueError(str(exc).splitlines()[0]) from None
        missing = [c for c in t.constituents if c not in seen]
        if missing:
            raise ValueError(f"task {t.name!r} is built on {', '.join(missing)}, which the bundle does not hold "
                             "before it")
        seen.add(t.name)
    init_refs = set()
    for i in inits:
        spec = _spec(i.architecture, f"initialization {i.ref}")
        _weights(files, i.actor, spec, i.features, f"initialization {i.ref}'s actor")
        _weights(files, i.critic, _critic(spec), i.features, f"initialization {i.ref}'s critic")
        init_refs.add(i.ref)
    refs: set[int] = set()
    for k in skills:
        what = f"skill {k.ref}"
        if k.task not in seen:
            raise ValueError(f"{what} is a skill of {k.task!r}, a task the bundle does not hold")
        if k.ref in refs:
            raise ValueError(f"{what} appears twice")
        if k.init is not None and k.init not in init_refs:
            raise ValueError(f"{what} names initialization {k.init}, which the bundle does not hold")
        unknown = [p for p, _ in k.parents if p not in refs]
        if unknown:
            raise ValueError(f"{what}'s lineage names skills {unknown}, which the bundle does not hold before it")
        if k.fidelity is not None and not 0 <= k.fidelity <= 1:
            raise ValueError(f"{what}: fidelity must be a share in [0, 1], got {k.fidelity}")
        if k.hyperparameters.get("learner", "a2c") in LEARNERS:  # a plugin's learner is checked where it is loaded
            try:
                config_from_stored(k.hyperparameters)
            except (InputError, TypeError) as exc:
                raise ValueError(f"{what}: hyperparameters are not a configuration of its learner, "
                                 f"{k.hyperparameters.get('learner', 'a2c')} ({str(exc).splitlines()[0]})") from None
        spec = _spec(k.architecture, what)
        _weights(files, k.actor, spec, k.features, f"{what}'s actor")
        _weights(files, k.critic, _critic(spec), k.features, f"{what}'s critic", empty=True)
        refs.add(k.ref)


def _spec(architecture: dict, what: str) -> NetworkSpec:
    try:
        spec = NetworkSpec.from_dict(architecture, "categorical")
    except (InputError, TypeError, AttributeError) as exc:
        raise ValueError(f"{what}: architecture {exc}") from None
    parameters = sum(math.prod(shape) for shape in spec.shapes().values())  # counted, not built
    if parameters > MAX_PARAMETERS:
        raise ValueError(f"{what}: its architecture declares {parameters:,} parameters, more than a bundle may hold "
                         f"({MAX_PARAMETERS:,})")
    return spec


def _critic(actor: NetworkSpec) -> NetworkSpec:
    return NetworkSpec(actor.inputs, actor.hidden, value(), actor.activation)


def _weights(files: dict[str, bytes], name: str, spec: NetworkSpec, features: list[str], what: str,
             empty: bool = False) -> None:
    """The blob ``name`` loads as safetensors with ``spec``'s tensors, of its shapes, all finite."""
    from safetensors.torch import load

    if name not in files:
        raise ValueError(f"{what}: {name} is not in the bundle")
    blob = files[name]
    if empty and not blob:
        return  # a skill stored without its critic
    if len(set(features)) != len(features):
        twice = sorted({f for f in features if features.count(f) > 1})
        raise ValueError(f"{what}: its features list {', '.join(twice)} more than once")
    if spec.inputs != len(features):
        raise ValueError(f"{what}: the network reads {spec.inputs} inputs and the skill lists {len(features)} "
                         "features")
    try:
        state = load(blob)
    except Exception as exc:  # safetensors raises its own error types for a malformed header
        raise ValueError(f"{what}: {name} is not valid safetensors ({exc})") from None
    expected = spec.shapes()
    got = {k: tuple(v.shape) for k, v in state.items()}
    if got != expected:
        raise ValueError(f"{what}: tensors {got} do not match its architecture, which needs {expected}")
    bad = [k for k, v in state.items() if not torch.isfinite(v).all()]
    if bad:
        raise ValueError(f"{what}: {', '.join(bad)} hold NaN or infinite values")
