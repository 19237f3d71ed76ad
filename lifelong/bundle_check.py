"""A bundle checked on its content before anything is stored: the manifest's sha256 proves the parts are the ones
it lists (integrity), never who wrote them or that they make sense, so every field is type-checked, every task
validated, the lineage resolved, and every weights blob loaded as safetensors with the shapes its network spec
and feature list call for and finite values. docs/cluster.md lists what is verified.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

import torch
from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr, ValidationError

from lifelong import skills_db
from lifelong.agents.spec import NetworkSpec, value
from lifelong.errors import InputError
from lifelong.tasks import TaskSpec


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


Number = StrictInt | StrictFloat


class BundleTask(_Strict):
    name: StrictStr
    spec: dict
    constituents: list[StrictStr]


class BundleInit(_Strict):
    ref: StrictInt
    features: list[StrictStr]
    architecture: dict
    seed: StrictInt
    actor: StrictStr
    critic: StrictStr


class BundleRun(_Strict):
    episodes: StrictInt
    steps_per_episode: StrictInt
    episode_rewards: list[Number]
    steps: StrictInt | None = None
    wall_time: Number | None = None
    package_version: StrictStr | None = None
    machine: StrictStr | None = None


class BundleEvaluation(_Strict):
    task: StrictStr | None
    arena: StrictStr
    trials: StrictInt
    episodes: StrictInt
    steps_per_episode: StrictInt
    per_trial: list
    mean: Number
    std: Number
    seeds: list[StrictInt] | None = None
    draws: StrictStr | None = None
    purpose: Literal["test", "check"] | None = None


class BundleSkill(_Strict):
    ref: StrictInt
    task: StrictStr
    origin: Literal["trained", "composed", "fine-tuned"]
    method: StrictStr | None
    coefficients: list[Number] | None
    fidelity: Number | None = None
    representation: Literal[1, 2]
    features: list[StrictStr]
    architecture: dict
    hyperparameters: dict | None
    seed: StrictInt | None
    arena: StrictStr | None
    tag: StrictStr | None
    init: StrictInt | None
    actor: StrictStr
    critic: StrictStr
    parents: list[Annotated[tuple[StrictInt, StrictStr], Field(strict=False)]]
    """[parent ref, role] pairs (a JSON list each)."""
    run: BundleRun | None
    evaluations: list[BundleEvaluation]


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
        return f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}"
    return str(exc).strip("'\"")


def _records(files: dict[str, bytes], name: str) -> list:
    try:
        data = json.loads(files[name])
    except KeyError:
        raise ValueError(f"{name} is missing") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{name} is not JSON ({exc})") from None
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
        spec = _spec(k.architecture, what)
        _weights(files, k.actor, spec, k.features, f"{what}'s actor")
        _weights(files, k.critic, _critic(spec), k.features, f"{what}'s critic", empty=True)
        refs.add(k.ref)


def _spec(architecture: dict, what: str) -> NetworkSpec:
    try:
        return NetworkSpec.from_dict(architecture, "categorical")
    except InputError as exc:
        raise ValueError(f"{what}: architecture {exc}") from None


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
    if len(set(features)) != len(features) or spec.inputs != len(features):
        raise ValueError(f"{what}: the network reads {spec.inputs} inputs and the skill lists {len(features)} "
                         "distinct features")
    try:
        state = load(blob)
    except Exception as exc:  # safetensors raises its own error types for a malformed header
        raise ValueError(f"{what}: {name} is not valid safetensors ({exc})") from None
    expected = {k: tuple(v.shape) for k, v in spec.module().state_dict().items()}
    got = {k: tuple(v.shape) for k, v in state.items()}
    if got != expected:
        raise ValueError(f"{what}: tensors {got} do not match its architecture, which needs {expected}")
    bad = [k for k, v in state.items() if not torch.isfinite(v).all()]
    if bad:
        raise ValueError(f"{what}: {', '.join(bad)} hold NaN or infinite values")
