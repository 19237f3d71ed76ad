"""Skill composition: pure functions from constituent state dicts to a compound's state dicts.

Method #1 (Eq. 1-2, Algorithm 1): every constituent reads the same state vector; average each parameter of the
actors, and separately of the critics. Method #2: constituents read task-specific vectors; each first-layer
weight matrix is first widened to the compound's vector (its columns placed at its features' positions by
name, zeros elsewhere), then all parameters are averaged. Coefficients weight the average (default 1/n).

Beyond the paper, side by side in the same API:

- ``task-arithmetic``: θ0 + λ Σ (θi − θ0) from the shared initial network θ0 the primitives were trained from.
  Where tasks are disjoint, each one moved different first-layer columns away from θ0; averaging dilutes each
  move by 1/n, task arithmetic keeps it whole (λ = coefficients, default 1 each).
- ``ensemble``: merges no weights. The constituents' networks are stacked side by side into one network with n
  times the hidden units whose output is the (weighted) mean of theirs: exactly the mean of the actors' logits
  and of the critics' values, in the same architecture family, so it is stored and run like any skill.

Every operator is one :class:`Operator` in :data:`OPERATORS`: its name, function, default representation,
requirements and description. The library, the CLI's ``--method`` help and the experiments read the registry;
nothing else switches on an operator's name. :func:`register_operator` adds one.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import torch

from lifelong.agents.networks import HIDDEN_BIAS, HIDDEN_WEIGHT, OUTPUT_BIAS, OUTPUT_WEIGHT
from lifelong.errors import InputError
from lifelong.representation import FULL, TASK_SPECIFIC, canonical

FIRST_LAYER = HIDDEN_WEIGHT


class Constituent(NamedTuple):
    """One skill to compose: its networks' state dicts, the features its input reads, and (for task
    arithmetic) the initial (actor, critic) it was trained from."""

    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    features: tuple[str, ...]
    init: tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]] | None = None


class Composed(NamedTuple):
    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    features: tuple[str, ...]
    coefficients: tuple[float, ...]
    fidelity: float | None = None
    """For an operator distilled into one network: the share of states whose most likely action it keeps."""


def _coefficients(n: int, coefficients: Sequence[float] | None, negative: bool = False) -> tuple[float, ...]:
    if coefficients is None:
        return tuple(1.0 / n for _ in range(n))
    if len(coefficients) != n:
        raise InputError(f"got {len(coefficients)} coefficients for {n} constituents; give one per constituent")
    return checked_coefficients(coefficients, negative)


def checked_coefficients(coefficients: Sequence[float], negative: bool = False) -> tuple[float, ...]:
    """Coefficients as floats, refusing NaN and infinities, and negative ones unless the operator documents
    them as meaningful (task arithmetic: a negative λ subtracts a skill)."""
    try:
        values = tuple(float(c) for c in coefficients)
    except (TypeError, ValueError):
        raise InputError(f"coefficients must be numbers, one per constituent; got {list(coefficients)!r}") from None
    bad = [c for c in values if not math.isfinite(c) or (c < 0 and not negative)]
    if bad:
        allowed = "finite numbers" if negative else "finite numbers >= 0"
        raise InputError(f"coefficients must be {allowed}; got {', '.join(map(str, bad))}")
    if not negative and not any(values):
        raise InputError("coefficients are all zero: give at least one positive coefficient")
    return values


def weighted_average(states: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """Σ c_i θ_i, parameter by parameter; every state dict must have the same keys and shapes."""
    keys = states[0].keys()
    for s in states[1:]:
        if s.keys() != keys or any(s[k].shape != states[0][k].shape for k in keys):
            raise InputError("constituents have different network architectures; composition averages "
                             "parameters and needs the same shapes (retrain with the same hidden width)")
    return {k: sum(c * s[k] for c, s in zip(coefficients, states)) for k in keys}


def method_1(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Average actors and critics of skills that share one state vector (representation #1). Where their
    vectors differ (a primitive that reads a plugin's sensor has the paper's 12 features and that sensor's),
    they are first lined up by feature name, as method 2 does."""
    _need_two(parts)
    if len({p.features for p in parts}) != 1:
        return _aligned(parts, coefficients, weighted_average)
    coef = _coefficients(len(parts), coefficients)
    return Composed(weighted_average([p.actor for p in parts], coef),
                    weighted_average([p.critic for p in parts], coef), parts[0].features, coef)


def widen(state: dict[str, torch.Tensor], features: Sequence[str], target: Sequence[str]) -> dict:
    """Place the first layer's columns at ``features``' positions in ``target``; zeros for the others."""
    w = state[FIRST_LAYER]
    wide = torch.zeros(w.shape[0], len(target), dtype=w.dtype)
    for col, name in enumerate(features):
        wide[:, list(target).index(name)] = w[:, col]
    return {**state, FIRST_LAYER: wide}


def _aligned(parts: Sequence[Constituent], coefficients: Sequence[float] | None, combine) -> Composed:
    """Widen every constituent to the compound's state vector (union by name), then ``combine`` the actors,
    and separately the critics, with the coefficients."""
    _need_two(parts)
    target = canonical(f for p in parts for f in p.features)
    coef = _coefficients(len(parts), coefficients)
    actors = [widen(p.actor, p.features, target) for p in parts]
    critics = [widen(p.critic, p.features, target) for p in parts]
    return Composed(combine(actors, coef), combine(critics, coef), target, coef)


def method_2(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Align task-specific state vectors into the compound's (union by name), then average."""
    return _aligned(parts, coefficients, weighted_average)


def task_arithmetic(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """θ0 + Σ λi (θi − θ0) for skills trained from the same initial network θ0. Constituents reading different
    vectors are lined up by feature name first; a feature a constituent does not read moves nothing for it."""
    _need_two(parts)
    if any(p.init is None for p in parts):
        raise InputError(_NO_INIT.format("task-arithmetic"))
    if len({p.features for p in parts}) != 1:
        parts = _lined_up(parts)
    inits = [p.init for p in parts]
    if not all(_same(i[0], inits[0][0]) and _same(i[1], inits[0][1]) for i in inits):
        raise InputError("task arithmetic needs constituents trained from one shared initialization; these were "
                         "not (train them with the same seed and representation)")
    lam = checked_coefficients(coefficients, negative=True) if coefficients is not None else tuple(1.0 for _ in parts)
    if len(lam) != len(parts):
        raise InputError(f"got {len(lam)} coefficients for {len(parts)} constituents; give one per constituent")
    actor0, critic0 = inits[0]

    def combine(states: list[dict], base: dict) -> dict:
        weighted_average(states, lam)  # shape check
        return {k: base[k] + sum(c * (s[k] - base[k]) for c, s in zip(lam, states)) for k in base}

    return Composed(combine([p.actor for p in parts], actor0), combine([p.critic for p in parts], critic0),
                    parts[0].features, lam)


def _lined_up(parts: Sequence[Constituent]) -> list[Constituent]:
    """Constituents widened to their features' union, each initial network's missing columns taken from a
    constituent that reads that feature (for one shared initialization they agree wherever two read one)."""
    target = canonical(f for p in parts for f in p.features)

    def init_column(role: int, name: str) -> torch.Tensor:
        owner = next(p for p in parts if name in p.features)
        return owner.init[role][FIRST_LAYER][:, owner.features.index(name)]

    out = []
    for p in parts:
        inits = []
        for role in (0, 1):
            wide = widen(p.init[role], p.features, target)
            for col, name in enumerate(target):
                if name not in p.features:
                    wide[FIRST_LAYER][:, col] = init_column(role, name)
            inits.append(wide)
        actor, critic = widen(p.actor, p.features, target), widen(p.critic, p.features, target)
        for role, state in ((0, actor), (1, critic)):  # an unread feature keeps its initial column: no move
            for col, name in enumerate(target):
                if name not in p.features:
                    state[FIRST_LAYER][:, col] = inits[role][FIRST_LAYER][:, col]
        out.append(Constituent(actor, critic, target, (inits[0], inits[1])))
    return out


def _same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def stack(states: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """One wide network computing Σ c_i net_i(x): hidden layers side by side, output layer scaled."""
    return {HIDDEN_WEIGHT: torch.cat([s[HIDDEN_WEIGHT] for s in states], 0),
            HIDDEN_BIAS: torch.cat([s[HIDDEN_BIAS] for s in states], 0),
            OUTPUT_WEIGHT: torch.cat([c * s[OUTPUT_WEIGHT] for c, s in zip(coefficients, states)], 1),
            OUTPUT_BIAS: sum(c * s[OUTPUT_BIAS] for c, s in zip(coefficients, states))}


def ensemble(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """The output ensemble: mean of the actors' logits and of the critics' values, merging no weights."""
    return _aligned(parts, coefficients, stack)


ComposeFunction = Callable[[Sequence[Constituent], Sequence[float] | None], Composed]
"""``(constituents, coefficients or None) -> Composed``: what an operator computes."""


@dataclass(frozen=True)
class Operator:
    """A composition operator and the facts the rest of the library needs about it."""

    name: str
    """What ``--method`` and ``Library.compose(method=...)`` take."""
    label: str
    """Its short name in tables and experiment run tags (``m1``)."""
    function: ComposeFunction
    representation: int
    """The representation of the constituent skills it composes by default (1: shared state, 2: task-specific)."""
    description: str
    """One line for ``--help`` and the docs."""
    shared_init: bool = False
    """It merges weights, which only works for networks grown from one initialization: the library warns
    when the constituents do not share one."""
    initial_networks: bool = False
    """It needs each constituent's stored initial networks (refused without them)."""
    same_architecture: bool = True
    """The constituents' hidden layers must have one width."""
    critics: bool = True
    """It composes the critics too, so every constituent must have a stored critic."""
    check: Callable[[Sequence[Constituent]], None] | None = None
    """A further check of the constituents (value-based operators: critics on one reward scale)."""
    calibrated: bool = False
    """Without coefficients the library calibrates them from the constituents' stored evaluations."""
    averages: bool = False
    """Its coefficients weight an average (Σ c_i θ_i): the library warns when given ones do not sum to 1."""


OPERATORS: dict[str, Operator] = {}


def register_operator(operator: Operator) -> Operator:
    """Add an operator to the registry (its name must be new)."""
    if operator.name in OPERATORS:
        raise InputError(f"a composition operator named {operator.name!r} is already registered")
    OPERATORS[operator.name] = operator
    return operator


for _op in (
    Operator("1", "m1", method_1, FULL, "the paper's method #1: average actors and critics over one shared state",
             shared_init=True, averages=True),
    Operator("2", "m2", method_2, TASK_SPECIFIC, "the paper's method #2: task-specific states aligned by feature "
             "name, then averaged", shared_init=True, averages=True),
    Operator("task-arithmetic", "task-arithmetic", task_arithmetic, FULL,
             "θ0 + Σ λi (θi − θ0) from the constituents' shared initial network", initial_networks=True),
    Operator("ensemble", "ensemble", ensemble, FULL, "no merge: the mean of the constituents' logits and values, "
             "as one wide network", same_architecture=False, averages=True),
):
    register_operator(_op)


def operator(name: str) -> Operator:
    """The registered operator ``name``."""
    if name not in OPERATORS:
        raise InputError(f"unknown composition method {name!r}: choose one of {', '.join(OPERATORS)}")
    return OPERATORS[name]


def check_requirements(op: Operator, parts: Sequence[Constituent]) -> None:
    """Refuse constituents that ``op`` cannot compose, naming what is missing."""
    if op.critics and any(not p.critic for p in parts):
        raise InputError(f"method {op.name} composes the critics too, and some constituent skills have no stored "
                         "critic; retrain them")
    if op.initial_networks and any(p.init is None for p in parts):
        raise InputError(_NO_INIT.format(op.name))
    if op.same_architecture and len({p.actor[HIDDEN_WEIGHT].shape[0] for p in parts}) > 1:
        raise InputError(f"method {op.name} merges parameters and needs one hidden width; these skills have "
                         f"{sorted({p.actor[HIDDEN_WEIGHT].shape[0] for p in parts})} (choose --method ensemble)")
    if op.check is not None:
        op.check(parts)


_NO_INIT = ("method {} needs each constituent's initial network; these skills were stored without one (retrain "
            "them with this version of lifelong)")


def compose(method: str, parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Compose with the registered operator ``method``, after checking its requirements."""
    op = operator(method)
    _need_two(parts)
    check_requirements(op, parts)
    return op.function(parts, coefficients)


def __getattr__(name: str):
    if name == "METHODS":
        warnings.warn("lifelong.composition.METHODS is deprecated: use OPERATORS (a registry of Operator)",
                      DeprecationWarning, stacklevel=2)
        return tuple(OPERATORS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _need_two(parts: Sequence[Constituent]) -> None:
    if len(parts) < 2:
        raise InputError(f"composition needs at least two constituent skills, got {len(parts)}")


from lifelong import value_composition  # noqa: E402,F401  (registers the value-based operators)
