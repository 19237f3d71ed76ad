"""Typed names inside an experiment: the tags its runs are stored under, and the keys of its test groups.

Tags are strings in the knowledge base (``quick/C1/scratch/t3``), so they must never change form: this is the
one place that writes them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple


@dataclass(frozen=True)
class RunTag:
    """``{scale}/{task}/{variant}/t{trial}``: the stable name an experiment's run is stored and found by."""

    scale: str
    task: str
    variant: str
    trial: int

    def __str__(self) -> str:
        return f"{self.scale}/{self.task}/{self.variant}/t{self.trial}"

    @classmethod
    def primitive(cls, scale: str, task: str, scaffolded: bool, representation: int, trial: int) -> RunTag:
        return cls(scale, task, f"{where(scaffolded)}/rep{representation}", trial)

    @classmethod
    def scratch(cls, scale: str, task: str, trial: int) -> RunTag:
        return cls(scale, task, "scratch", trial)

    @classmethod
    def composed(cls, scale: str, task: str, label: str, trial: int) -> RunTag:
        return cls(scale, task, f"composed-{label}", trial)

    @classmethod
    def fine_tuned(cls, scale: str, task: str, share: float, trial: int, settings: str = "") -> RunTag:
        """``settings``: the fine-tuning's :attr:`~lifelong.rooms.training.FineTuning.suffix`."""
        return cls(scale, task, f"fine-tuned{settings}-{share:.0%}", trial)


def where(scaffolded: bool) -> str:
    return "scaffolded" if scaffolded else "non-scaffolded"


class Group(NamedTuple):
    """One policy tested over the experiment's trials on one task's reward."""

    reward: str
    """The task whose reward counts."""
    skills: list[int | None]
    """The skill tested in each trial; None is the uniform random policy."""


class PrimitiveKey(NamedTuple):
    """A Table II group: a primitive's skills of one representation, trained with or without its scaffold."""

    task: str
    scaffolded: bool
    representation: int


Role = Literal["scratch", "random", "alone", "variant"]


class CompoundKey(NamedTuple):
    """A Table III group: a compound's policy, by the role it plays in the comparison and its label."""

    task: str
    role: Role
    label: str
    """``scratch``, ``random``, ``p1 alone``, or a variant's label (``m1``, ``m1 + fine-tune 10%``)."""
