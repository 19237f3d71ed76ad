"""State representations: which named features of the state a skill's networks read.

Representation #1 is the shared vector: the paper's 12 features, plus every feature of any other sensor the task
reads (for the paper's tasks, exactly the paper's vector). #2 is task-specific, and a compound's vector is the
union of its constituents' features (paper, Fig. 8). Features are named, so alignment is always by name.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lifelong.arenas.features import (
    SensorError,
    canonical,
    columns,
    feature_names,
    full_features,
    robot_features,
    unknown_features_message,
)
from lifelong.arenas.robot_files import load_robot
from lifelong.errors import InputError

FULL = 1
TASK_SPECIFIC = 2


def validate_features(features: Sequence[str], robot: str | None = None) -> tuple[str, ...]:
    """Check names against the registered sensors (another robot than the e-puck: its own features) and return
    them in canonical order."""
    known = robot_features(robot)
    if isinstance(features, str) or not features:
        raise InputError(f"the feature list is empty: name at least one of {', '.join(known)}")
    unknown = [f for f in features if f not in known]
    if unknown and not load_robot(robot).epuck_world:
        raise InputError(f"feature(s) {', '.join(unknown)}: the {robot} carries no sensor that provides them. "
                         f"Its features: {', '.join(known)}")
    if unknown:
        raise InputError(unknown_features_message(unknown))
    return canonical(features)


def feature_indices(features: Sequence[str], available: Sequence[str] | None = None) -> np.ndarray:
    """Column indices of ``features`` in a state whose columns are ``available`` (default: every registered
    feature, the columns of a world built now)."""
    try:
        return columns(features, feature_names() if available is None else available)
    except SensorError as exc:
        raise InputError(str(exc)) from None


def features_for(representation: int, task_features: Sequence[str], robot: str | None = None) -> tuple[str, ...]:
    """The input features of a skill of the given representation (1 or 2) of a task of ``robot`` (default the
    e-puck; another robot's representation #1 is every feature it has)."""
    if representation == FULL:
        return full_features(task_features) if load_robot(robot).epuck_world else canonical(robot_features(robot))
    if representation == TASK_SPECIFIC:
        return canonical(task_features)
    raise InputError(f"representation must be 1 (shared state vector) or 2 (task-specific), got {representation}")
