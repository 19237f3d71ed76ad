"""The operator registry and the records operators exchange: a :class:`Constituent` in, a :class:`Composed`
out. Every operator is one :class:`Operator` in :data:`OPERATORS`: its name, function, default representation,
requirements and description. The library, the CLI's ``--method`` help and the experiments read the registry;
nothing else switches on an operator's name. :func:`register_operator` adds one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import torch

from lifelong.agents.spec import LOG_STD, linear_keys
from lifelong.errors import InputError


class Constituent(NamedTuple):
    """One skill to compose: its networks' state dicts, the features its input reads, and (for task
    arithmetic) the initial (actor, critic) it was trained from."""

    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    features: tuple[str, ...]
    init: tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]] | None = None
    entropy_coef: float | None = None
    """The entropy weight the skill was trained with, β of ``Q ≈ V + β log π`` (and-min); None: the
    learner's default."""
    learner: str = "a2c"
    """The learner that trained it (``lifelong.LEARNERS``)."""


class Composed(NamedTuple):
    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    features: tuple[str, ...]
    coefficients: tuple[float, ...]
    fidelity: float | None = None
    """For an operator distilled into one network: the share of states whose most likely action it keeps."""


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
    any_depth: bool = False
    """It composes networks of different depths (no built-in operator does: each merges or stacks layers)."""
    critics: bool = True
    """It composes the critics too, so every constituent must have a stored critic."""
    check: Callable[[Sequence[Constituent]], None] | None = None
    """A further check of the constituents (value-based operators: critics on one reward scale)."""
    calibrated: bool = False
    """Without coefficients the library calibrates them from the constituents' stored evaluations."""
    averages: bool = False
    """Its coefficients weight an average (Σ c_i θ_i): the library warns when given ones do not sum to 1."""
    same_learner: bool = False
    """It reads the constituents' policies through their learner's objective (and-min: softmax(Q / β)), so they
    must come from one learner."""
    gaussian: str | None = None
    """None: it composes skills with a Gaussian head (continuous actions) too. Otherwise why it cannot, which
    the refusal says."""
    or_function: ComposeFunction | None = None
    """What it computes for an OR, where that differs from its AND (arbitration: for an AND the constituent most
    in trouble acts, for an OR the one best placed). None: ``function`` for both, because it does not read the
    compound's logic (parameter averages, ensembles) or composes only one kind."""
    compounds: tuple[str, ...] = ("and", "or")
    """The kinds of compound it has a meaning for; another is refused with ``refusal``."""
    refusal: str = ""
    """Why it refuses the kinds of compound it does not compose."""

    def function_for(self, kind: str) -> ComposeFunction:
        """What composes a compound of ``kind`` (``and`` or ``or``), refusing a kind it has no meaning for."""
        if kind not in self.compounds:
            raise InputError(f"method {self.name} does not compose an {kind.upper()}: {self.refusal}")
        return self.or_function if kind == "or" and self.or_function is not None else self.function


OPERATORS: dict[str, Operator] = {}
"""Filled as :mod:`lifelong.composition` is imported: its merge operators, then its value operators."""


def register_operator(operator: Operator) -> Operator:
    """Add an operator to the registry (its name must be new)."""
    if operator.name in OPERATORS:
        raise InputError(f"a composition operator named {operator.name!r} is already registered")
    OPERATORS[operator.name] = operator
    return operator


def operators_for(kind: str) -> list[Operator]:
    """The registered operators that compose a compound of ``kind`` (``and`` or ``or``)."""
    return [op for op in OPERATORS.values() if kind in op.compounds]


def operator(name: str) -> Operator:
    """The registered operator ``name``."""
    if name not in OPERATORS:
        raise InputError(f"unknown composition method {name!r}: choose one of {', '.join(OPERATORS)}")
    return OPERATORS[name]


def refuse_continuous(op: Operator) -> None:
    """Refuse an operator with no meaning for skills of continuous actions (before anything trains for it)."""
    if op.gaussian is not None:
        raise InputError(f"method {op.name} does not compose skills with continuous actions: {op.gaussian}. "
                         "Use method 1, 2, task-arithmetic, ensemble or product-of-experts")


def check_requirements(op: Operator, parts: Sequence[Constituent]) -> None:
    """Refuse constituents that ``op`` cannot compose, naming what is missing."""
    kinds = {LOG_STD in p.actor for p in parts}
    if len(kinds) > 1:
        raise InputError(f"method {op.name} cannot compose a skill of discrete actions with one of continuous "
                         "actions: they are skills of different robots")
    if True in kinds:
        refuse_continuous(op)
    if op.critics and any(not p.critic for p in parts):
        raise InputError(f"method {op.name} composes the critics too, and some constituent skills have no stored "
                         "critic; retrain them")
    if op.initial_networks and any(p.init is None for p in parts):
        raise InputError(NO_INIT.format(op.name))
    shapes = {tuple((k, tuple(v.shape[:1])) for k, v in sorted(p.actor.items())) for p in parts}
    widths = sorted({tuple(int(p.actor[w].shape[0]) for w, _ in linear_keys(p.actor)[:-1]) for p in parts})
    if not op.any_depth and len({len(w) for w in widths}) > 1:
        takers = [o.name for o in OPERATORS.values() if o.any_depth]
        raise InputError(f"method {op.name} needs constituents of one depth; these skills have hidden layers "
                         f"{widths}. " + (f"Choose --method {' or '.join(takers)}, which take any depth"
                                          if takers else "No operator composes networks of different depths: "
                                          "train the constituents with as many --hidden layers"))
    if op.same_architecture and len(shapes) > 1:
        takers = [o.name for o in OPERATORS.values() if not o.same_architecture]
        raise InputError(f"method {op.name} merges parameters and needs one network shape; these skills have "
                         f"hidden layers {widths} (choose --method {', '.join(takers)}: they take layers of any "
                         "widths, one depth)")
    if op.same_learner and len({p.learner for p in parts}) > 1:
        raise InputError(f"method {op.name} reads each policy through its learner's objective, and these skills "
                         f"come from different learners ({', '.join(sorted({p.learner for p in parts}))}); "
                         "compose skills of one learner, or use method 1, 2 or ensemble")
    if op.check is not None:
        op.check(parts)


NO_INIT = ("method {} needs each constituent's initial network; these skills were stored without one (retrain "
            "them with this version of lifelong)")


def compose(method: str, parts: Sequence[Constituent], coefficients: Sequence[float] | None = None,
            kind: str = "and") -> Composed:
    """Compose an AND (``kind="or"``: an OR) with the registered operator ``method``, after checking its
    requirements."""
    op = operator(method)
    function = op.function_for(kind)
    need_two(parts)
    check_requirements(op, parts)
    return function(parts, coefficients)


def need_two(parts: Sequence[Constituent]) -> None:
    if len(parts) < 2:
        raise InputError(f"composition needs at least two constituent skills, got {len(parts)}")


