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
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import torch

from lifelong.errors import InputError
from lifelong.representation import canonical

FIRST_LAYER = "0.weight"
METHODS = ("1", "2", "task-arithmetic", "ensemble")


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


def _coefficients(n: int, coefficients: Sequence[float] | None) -> tuple[float, ...]:
    if coefficients is None:
        return tuple(1.0 / n for _ in range(n))
    if len(coefficients) != n:
        raise InputError(f"got {len(coefficients)} coefficients for {n} constituents; give one per constituent")
    return tuple(float(c) for c in coefficients)


def weighted_average(states: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """Σ c_i θ_i, parameter by parameter; every state dict must have the same keys and shapes."""
    keys = states[0].keys()
    for s in states[1:]:
        if s.keys() != keys or any(s[k].shape != states[0][k].shape for k in keys):
            raise InputError("constituents have different network architectures; composition averages "
                             "parameters and needs the same shapes (retrain with the same hidden width)")
    return {k: sum(c * s[k] for c, s in zip(coefficients, states)) for k in keys}


def method_1(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Average actors and critics of skills that share one state vector (representation #1)."""
    _need_two(parts)
    if len({p.features for p in parts}) != 1:
        raise InputError("method 1 needs constituents with the same state vector (representation 1); these read "
                         f"{' / '.join(','.join(p.features) for p in parts)} — use method 2")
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
    """θ0 + Σ λi (θi − θ0) for skills of one representation trained from the same initial network θ0."""
    _need_two(parts)
    if len({p.features for p in parts}) != 1:
        raise InputError("task arithmetic needs constituents with the same state vector (representation 1)")
    if any(p.init is None for p in parts):
        raise InputError("task arithmetic needs each constituent's initial network; these skills were stored "
                         "without one (retrain them with this version of lifelong)")
    inits = [p.init for p in parts]
    if not all(_same(i[0], inits[0][0]) and _same(i[1], inits[0][1]) for i in inits):
        raise InputError("task arithmetic needs constituents trained from one shared initialization; these were "
                         "not (train them with the same seed and representation)")
    lam = tuple(float(c) for c in coefficients) if coefficients is not None else tuple(1.0 for _ in parts)
    if len(lam) != len(parts):
        raise InputError(f"got {len(lam)} coefficients for {len(parts)} constituents; give one per constituent")
    actor0, critic0 = inits[0]

    def combine(states: list[dict], base: dict) -> dict:
        weighted_average(states, lam)  # shape check
        return {k: base[k] + sum(c * (s[k] - base[k]) for c, s in zip(lam, states)) for k in base}

    return Composed(combine([p.actor for p in parts], actor0), combine([p.critic for p in parts], critic0),
                    parts[0].features, lam)


def _same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def stack(states: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """One wide network computing Σ c_i net_i(x): hidden layers side by side, output layer scaled."""
    return {"0.weight": torch.cat([s["0.weight"] for s in states], 0),
            "0.bias": torch.cat([s["0.bias"] for s in states], 0),
            "2.weight": torch.cat([c * s["2.weight"] for c, s in zip(coefficients, states)], 1),
            "2.bias": sum(c * s["2.bias"] for c, s in zip(coefficients, states))}


def ensemble(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """The output ensemble: mean of the actors' logits and of the critics' values, merging no weights."""
    return _aligned(parts, coefficients, stack)


def compose(method: str, parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Dispatch by method name (one of ``METHODS``)."""
    methods = {"1": method_1, "2": method_2, "task-arithmetic": task_arithmetic, "ensemble": ensemble}
    if method not in methods:
        raise InputError(f"unknown composition method {method!r}: choose one of {', '.join(METHODS)}")
    return methods[method](parts, coefficients)


def _need_two(parts: Sequence[Constituent]) -> None:
    if len(parts) < 2:
        raise InputError(f"composition needs at least two constituent skills, got {len(parts)}")
