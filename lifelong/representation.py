"""State representations: which named features of the 12-bit state a skill's networks read.

Representation #1 is the full vector for every task; #2 is task-specific, and a compound's vector is the union
of its constituents' features in canonical order (paper, Fig. 8). Features are named, so alignment is by name.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from arenas import FEATURES
from lifelong.errors import InputError

FULL = 1
TASK_SPECIFIC = 2


def validate_features(features: Sequence[str]) -> tuple[str, ...]:
    """Check names and return them in canonical order."""
    if not features:
        raise InputError(f"the feature list is empty: name at least one of {', '.join(FEATURES)}")
    unknown = [f for f in features if f not in FEATURES]
    if unknown:
        raise InputError(f"unknown feature(s) {', '.join(unknown)}: choose from {', '.join(FEATURES)}")
    return canonical(features)


def canonical(features: Iterable[str]) -> tuple[str, ...]:
    """The features' union in the order of the paper's state vector."""
    wanted = set(features)
    return tuple(f for f in FEATURES if f in wanted)


def feature_indices(features: Sequence[str]) -> np.ndarray:
    """Column indices of ``features`` in the full state vector."""
    return np.array([FEATURES.index(f) for f in features], dtype=np.int64)


def features_for(representation: int, task_features: Sequence[str]) -> tuple[str, ...]:
    """The input features of a skill of the given representation (1 or 2)."""
    if representation == FULL:
        return tuple(FEATURES)
    if representation == TASK_SPECIFIC:
        return canonical(task_features)
    raise InputError(f"representation must be 1 (shared state vector) or 2 (task-specific), got {representation}")
