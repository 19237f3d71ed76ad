"""Helpers that operators share: coefficients, parameter averages, widening a first layer to a compound's
state vector by feature name, and stacking networks side by side. Public, so that an operator of a user's own
(:func:`~lifelong.composition.register_operator`) is built from the same pieces as the built-in ones."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from lifelong.agents.networks import HIDDEN_WEIGHT
from lifelong.agents.spec import LOG_STD, linear_keys
from lifelong.composition.registry import Composed, Constituent, need_two
from lifelong.errors import InputError
from lifelong.representation import canonical

FIRST_LAYER = HIDDEN_WEIGHT


def coefficients_for(n: int, coefficients: Sequence[float] | None, negative: bool = False) -> tuple[float, ...]:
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


def widen(state: dict[str, torch.Tensor], features: Sequence[str], target: Sequence[str]) -> dict:
    """Place the first layer's columns at ``features``' positions in ``target``; zeros for the others."""
    w = state[FIRST_LAYER]
    wide = torch.zeros(w.shape[0], len(target), dtype=w.dtype)
    for col, name in enumerate(features):
        wide[:, list(target).index(name)] = w[:, col]
    return {**state, FIRST_LAYER: wide}


def aligned(parts: Sequence[Constituent], coefficients: Sequence[float] | None, combine) -> Composed:
    """Widen every constituent to the compound's state vector (union by name), then ``combine`` the actors,
    and separately the critics, with the coefficients."""
    need_two(parts)
    target = canonical(f for p in parts for f in p.features)
    coef = coefficients_for(len(parts), coefficients)
    actors = [widen(p.actor, p.features, target) for p in parts]
    critics = [widen(p.critic, p.features, target) for p in parts]
    return Composed(combine(actors, coef), combine(critics, coef), target, coef)


def lined_up(parts: Sequence[Constituent]) -> list[Constituent]:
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


def same_weights(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def stack(states: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """One wide network computing Σ c_i net_i(x): the first hidden layers side by side, deeper hidden layers
    block-diagonal (each constituent's units feed only its own), the output layer scaled and summed."""
    layers = linear_keys(states[0])
    if any(linear_keys(s) != layers for s in states):
        raise InputError("the ensemble stacks networks of one depth; these constituents differ in depth")
    out = {}
    for i, (w, b) in enumerate(layers):
        if i == len(layers) - 1:
            out[w] = torch.cat([c * s[w] for c, s in zip(coefficients, states)], 1)
            out[b] = sum(c * s[b] for c, s in zip(coefficients, states))
        elif i == 0:
            out[w], out[b] = torch.cat([s[w] for s in states], 0), torch.cat([s[b] for s in states], 0)
        else:
            out[w], out[b] = torch.block_diag(*[s[w] for s in states]), torch.cat([s[b] for s in states], 0)
    if LOG_STD in states[0]:  # a Gaussian head: its mean is the sum above; its log-std, like every weight, averaged
        out[LOG_STD] = sum(c * s[LOG_STD] for c, s in zip(coefficients, states)) / sum(coefficients)
    return out


