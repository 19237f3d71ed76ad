"""Merge operators: pure functions from constituent state dicts to a compound's state dicts.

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

from lifelong.composition.registry import NO_INIT, Composed, Constituent, Operator, need_two, register_operator
from lifelong.composition.weights import (
    aligned,
    checked_coefficients,
    coefficients_for,
    lined_up,
    same_weights,
    stack,
    weighted_average,
)
from lifelong.errors import InputError
from lifelong.representation import FULL, TASK_SPECIFIC


def method_1(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Average actors and critics of skills that share one state vector (representation #1). Where their
    vectors differ (a primitive that reads a plugin's sensor has the paper's 12 features and that sensor's),
    they are first lined up by feature name, as method 2 does."""
    need_two(parts)
    if len({p.features for p in parts}) != 1:
        return aligned(parts, coefficients, weighted_average)
    coef = coefficients_for(len(parts), coefficients)
    return Composed(weighted_average([p.actor for p in parts], coef),
                    weighted_average([p.critic for p in parts], coef), parts[0].features, coef)


def method_2(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Align task-specific state vectors into the compound's (union by name), then average."""
    return aligned(parts, coefficients, weighted_average)


def task_arithmetic(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """θ0 + Σ λi (θi − θ0) for skills trained from the same initial network θ0. Constituents reading different
    vectors are lined up by feature name first; a feature a constituent does not read moves nothing for it."""
    need_two(parts)
    if any(p.init is None for p in parts):
        raise InputError(NO_INIT.format("task-arithmetic"))
    if len({p.features for p in parts}) != 1:
        parts = lined_up(parts)
    inits = [p.init for p in parts]
    if not all(same_weights(i[0], inits[0][0]) and same_weights(i[1], inits[0][1]) for i in inits):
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


def ensemble(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """The output ensemble: mean of the actors' logits and of the critics' values, merging no weights."""
    return aligned(parts, coefficients, stack)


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


