"""Refusals found by trying the project as a careful user would: each leaves the knowledge base byte-identical
and says what is true (the skills and counts it names), not only that something failed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import pytest

import lifelong
from lifelong import A2CConfig, Budget
from lifelong.agents.a2c import A2C
from tests.helpers import invoke, snapshot


@pytest.fixture(scope="module")
def deep_and_shallow(tmp_path_factory):
    """p1 with two hidden layers of 64, p3 with one of 32: skills of different depths."""
    tmp = tmp_path_factory.mktemp("depths")
    db = tmp / "kb.db"
    for task, hidden in (("p1", ["--hidden", "64", "--hidden", "64"]), ("p3", [])):
        r = invoke(db, "train", task, "--episodes", "1", "--steps", "64", *hidden)
        assert r.exit_code == 0, r.output
    return tmp


@pytest.mark.parametrize("method", ["product-of-experts", "1", "2", "ensemble", "arbitration"])
def test_skills_of_different_depths_are_refused_by_every_operator_before_anything_is_stored(deep_and_shallow,
                                                                                          method):
    before = snapshot(deep_and_shallow)
    r = invoke(deep_and_shallow / "kb.db", "compose", "C1", "--skill", "p1=1", "--skill", "p3=2", "--method", method)
    assert r.exit_code == 2 and snapshot(deep_and_shallow) == before  # product-of-experts calibrated first: an
    assert "one depth" in r.output and "(32,), (64, 64)" in r.output   # evaluation of skill 1 was stored
    assert "choose --method ensemble" not in r.output  # which refused them too


class Wandering(A2C):
    """A learner a plugin would register."""


@dataclass(frozen=True)
class WanderingConfig(A2CConfig):
    learner: ClassVar[str] = "wandering-test"


def test_a_fine_tuning_whose_learner_is_not_loaded_is_refused_before_the_composition_is_stored(tmp_path):
    db = tmp_path / "kb.db"
    lifelong.register_learner(Wandering, WanderingConfig)
    try:
        lib = lifelong.Library(str(db))
        lib.train_many(["p1", "p3"], Budget(1, 64), config=WanderingConfig(robots=4, n_steps=4), executor="inline")
        lib.close()
    finally:
        lifelong.LEARNERS.pop("wandering-test")  # as in a process that has not loaded the plugin
    before = snapshot(tmp_path)
    r = invoke(db, "compose", "C1", "--skill", "p1=1", "--skill", "p3=2", "--method", "1", "--fine-tune", "1")
    assert r.exit_code == 2 and snapshot(tmp_path) == before, r.output
    assert "unknown learner 'wandering-test'" in r.output and "--plugin" in r.output
