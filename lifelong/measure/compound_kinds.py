"""What kind of compound a task is, measured: complementary, contradictory or disjoint (the paper's future work,
second point, defines the three; docs/composition.md states the thresholds and why).

For each pair of constituents, over the states the compound's test visits, each state is one of:

- **indifferent**: one of the two has no preference there: its policy is near uniform (normalized entropy at
  least :data:`UNIFORM_ENTROPY`), or the features it reads never vary over the visited states (it cannot
  respond to anything that happens);
- **agree**: both care and their preferred actions are the same (continuous actions: their means point the
  same way, cosine at least :data:`SAME_DIRECTION`);
- **opposed**: both care and one's preferred action is the other's least preferred (continuous: the means
  point in opposite directions, cosine below 0);
- **other**: both care and want different, not opposite, actions.

A pair is complementary, contradictory or disjoint by the largest of ``agree``, ``opposed`` and ``indifferent +
other`` (ties go to disjoint); a compound of more than two constituents by the mean shares over its pairs.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from lifelong.agents.spec import NetworkSpec
from lifelong.measure.trials import Policy, numpy_actor
from lifelong.numerics import portable_math as pm
from lifelong.rooms.views import Record

UNIFORM_ENTROPY = 0.9
"""A discrete policy whose action entropy is at least this share of the maximum (log of the action count) is
indifferent: for three actions, no action above about 0.6."""
SAME_DIRECTION = 0.5
"""Continuous actions agree when the cosine of the two means is at least this (within 60 degrees)."""
KINDS = ("complementary", "contradictory", "disjoint")


@dataclass(frozen=True)
class PairShares(Record):
    """How two constituents' preferences relate over the visited states (shares of the states, summing to 1)."""

    a: str
    b: str
    agree: float
    opposed: float
    indifferent: float
    other: float
    kind: str


@dataclass(frozen=True)
class CompoundKind(Record):
    """What ``lifelong diagnose`` reports as the compound's kind, with its numbers."""

    kind: str
    agree: float
    opposed: float
    indifferent: float
    other: float
    states: int
    pairs: list[PairShares]


def kind_of(agree: float, opposed: float, neither: float) -> str:
    """The kind whose share is the largest; a tie goes to disjoint, the paper's default."""
    best = max(agree, opposed, neither)
    if neither == best:
        return "disjoint"
    return "complementary" if agree == best else "contradictory"


class _Preferences:
    """One constituent's preferences on every visited state: what it wants, and where it is indifferent."""

    def __init__(self, policy: Policy, states: np.ndarray, features: Sequence[str]) -> None:
        x, out = outputs(policy, states, features)
        self.continuous = is_continuous(policy)
        idle = np.full(len(x), bool(np.all(x == x[:1], axis=0).all()))  # its inputs never vary: it cannot respond
        if self.continuous:
            self.mean = out
            self.indifferent = idle
            return
        self.best, self.worst = out.argmax(axis=1), out.argmin(axis=1)
        self.indifferent = idle | (normalized_entropy(out) >= UNIFORM_ENTROPY)


def outputs(policy: Policy, states: np.ndarray, features: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(the columns of ``states`` the policy reads, its actor's outputs there: logits, or a Gaussian's means)."""
    x = states[:, [list(features).index(n) for n in policy.features]].astype(np.float32)
    return x, numpy_actor(policy.architecture, policy.actor)(x).astype(np.float64)


def is_continuous(policy: Policy) -> bool:
    return NetworkSpec.from_dict(policy.architecture, "categorical").head.kind == "gaussian"


def normalized_entropy(logits: np.ndarray) -> np.ndarray:
    """Each row's action entropy as a share of the maximum, log(actions): 1 is the uniform policy."""
    z = pm.exp_array(np.asarray(logits - logits.max(axis=1, keepdims=True), np.float64))
    p = z / z.sum(axis=1, keepdims=True)
    return -(p * pm.log_array(np.maximum(p, 1e-12))).sum(axis=1) / pm.log(float(p.shape[1]))


def action_entropy(policy: Policy, states: np.ndarray, features: Sequence[str]) -> float | None:
    """A discrete policy's mean normalized action entropy over ``states`` (1: it acts uniformly at random, the
    "neutral" policy the paper expects of contradictory tasks averaged); None for continuous actions."""
    if is_continuous(policy):
        return None
    return float(normalized_entropy(outputs(policy, states, features)[1]).mean())


def _pair(a: _Preferences, b: _Preferences) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(agree, opposed, indifferent) masks over the states."""
    indifferent = a.indifferent | b.indifferent
    if a.continuous:
        norms = np.linalg.norm(a.mean, axis=1) * np.linalg.norm(b.mean, axis=1)
        cosine = (a.mean * b.mean).sum(axis=1) / np.maximum(norms, 1e-12)
        agree, opposed = cosine >= SAME_DIRECTION, cosine < 0.0
    else:
        agree = a.best == b.best
        opposed = ~agree & ((a.best == b.worst) | (b.best == a.worst))
    return agree & ~indifferent, opposed & ~indifferent, indifferent


def measure_kind(constituents: Mapping[str, Policy], states: np.ndarray, features: Sequence[str],
                 weights: np.ndarray | None = None) -> CompoundKind:
    """The compound's kind over ``states`` (rows over ``features``; each row counted ``weights`` times, default
    once), from its ``constituents``' policies."""
    if len(constituents) < 2:
        raise ValueError("a compound's kind relates two constituents or more")
    w = np.ones(len(states)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    prefs = {name: _Preferences(p, states, features) for name, p in constituents.items()}
    pairs = []
    for a, b in itertools.combinations(prefs, 2):
        agree, opposed, indifferent = _pair(prefs[a], prefs[b])
        shares = [float(w[m].sum()) for m in (agree, opposed, indifferent)]
        other = max(0.0, 1.0 - sum(shares))
        pairs.append(PairShares(a, b, *shares, other, kind_of(shares[0], shares[1], shares[2] + other)))
    mean = {k: float(np.mean([getattr(p, k) for p in pairs])) for k in ("agree", "opposed", "indifferent", "other")}
    return CompoundKind(kind_of(mean["agree"], mean["opposed"], mean["indifferent"] + mean["other"]), **mean,
                        states=len(states), pairs=pairs)
