"""Skill composition: pure functions from constituent state dicts to a compound's state dicts.

Method #1 (Eq. 1-2, Algorithm 1): every constituent reads the same state vector; average each parameter of the
actors, and separately of the critics. Method #2: constituents read task-specific vectors; each first-layer
weight matrix is first widened to the compound's vector (its columns placed at its features' positions by
name, zeros elsewhere), then all parameters are averaged. Coefficients weight the average (default 1/n).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import torch

from lifelong.errors import InputError
from lifelong.representation import canonical

FIRST_LAYER = "0.weight"
METHODS = ("1", "2")


class Constituent(NamedTuple):
    """One skill to compose: its networks' state dicts and the features its input reads."""

    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    features: tuple[str, ...]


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


def method_2(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Align task-specific state vectors into the compound's (union by name), then average."""
    _need_two(parts)
    target = canonical(f for p in parts for f in p.features)
    coef = _coefficients(len(parts), coefficients)
    actors = [widen(p.actor, p.features, target) for p in parts]
    critics = [widen(p.critic, p.features, target) for p in parts]
    return Composed(weighted_average(actors, coef), weighted_average(critics, coef), target, coef)


def compose(method: str, parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Dispatch by method name ('1' or '2')."""
    if method == "1":
        return method_1(parts, coefficients)
    if method == "2":
        return method_2(parts, coefficients)
    raise InputError(f"unknown composition method {method!r}: choose one of {', '.join(METHODS)}")


def _need_two(parts: Sequence[Constituent]) -> None:
    if len(parts) < 2:
        raise InputError(f"composition needs at least two constituent skills, got {len(parts)}")
