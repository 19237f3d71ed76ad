"""A policy as data (an actor's weights, its architecture, the features it reads) and how evaluations draw its
actions: records the knowledge base hands out, apart from the batched trials that run them (so reading a skill
loads neither torch nor the simulator)."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from lifelong.errors import InputError

if TYPE_CHECKING:
    import numpy as np
    import torch


class Policy(NamedTuple):
    """An actor network and the features it reads; ``actor=None`` is the uniform random policy. The actor's
    weights are torch tensors, or numpy arrays where a policy travels to a worker process."""

    actor: dict[str, torch.Tensor | np.ndarray] | None
    architecture: dict | None
    features: tuple[str, ...]
    robot: str | None = None
    """The robot the skill was trained on (None: not recorded, taken to be the arena's)."""


RANDOM = Policy(None, None, ())

DRAWS = "per-trial"
"""How evaluations draw actions, as stored with them: one stream per trial, from its seed. Evaluations stored
before it (``draws`` empty) drew from one stream per batch, and are not reused as if they were equal."""

DRAWN = "per-trial+gaussian-drawn"
"""The same, where Gaussian skills drew ``mean + std * N(0, 1)`` instead of acting by their mean
(``deterministic=False``); stored apart, since the two give different rewards."""


def by_mean(actions: str) -> bool:
    """Whether ``--actions`` (``mean`` or ``drawn``) has Gaussian skills act by their mean; other values are
    refused."""
    if actions not in ("mean", "drawn"):
        raise InputError(f"--actions must be mean (a Gaussian skill acts by its mean) or drawn (it draws "
                         f"mean + std * N(0, 1) as in training), got {actions!r}")
    return actions == "mean"


def draws_label(deterministic: bool = True) -> str:
    """What an evaluation stores as its ``draws``: :data:`DRAWS`, or :data:`DRAWN` where Gaussian skills drew."""
    return DRAWS if deterministic else DRAWN
