"""Refusals found by trying the project as a careful user would: each leaves the knowledge base byte-identical
and says what is true (the skills and counts it names), not only that something failed."""

from __future__ import annotations

import json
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


def test_the_resume_of_an_interrupted_train_says_what_it_returns_resumes_and_trains(tmp_path):
    """Interrupted after two of four runs (the third left a checkpoint), the same command returns the two, resumes
    the third and trains the fourth, and says exactly that."""
    from lifelong import Interrupted
    from lifelong.rooms.stop import STOP_REQUESTED

    db = tmp_path / "kb.db"
    args = ("train", "p1", "--episodes", "2", "--steps", "256", "--trials", "4", "--executor", "inline")
    lib = lifelong.Library(str(db))

    armed = []

    def after_two(index: int, outcome) -> None:
        armed.append(index)

    def stop_in_the_third(episode: int, total: int, reward: float) -> None:
        if len(armed) == 2:  # what Ctrl-C sets: the third run stops at its next update, checkpointed
            STOP_REQUESTED.request()

    config = lifelong.agents.learners.robot_defaults("e-puck")
    with pytest.raises(Interrupted):
        lib.train("p1", budget=Budget(2, 256), trials=4, config=config, executor="inline",
                  checkpoint_dir=lib.checkpoint_dir, on_job=after_two, on_episode=stop_in_the_third)
    STOP_REQUESTED.clear()
    stored = [k.id for t in lib.report() for k in t.skills]
    lib.close()
    assert len(stored) == 2
    r = invoke(db, *args)
    assert r.exit_code == 0, r.output
    assert "already hold runs" not in r.output  # it stores nothing new for the two that finished
    assert "trained 2 runs (1 resumed from checkpoints), returned 2 already stored" in r.output
    assert r.output.count("skill(s) 1, 2, 3, 4") == 1
    again = invoke(db, *args)  # a fresh batch of the same runs: four more skills, and it says so
    assert "note: skill(s) 1, 2, 3, 4 already hold runs" in again.output and "trained 4 runs;" in again.output


def test_evaluate_on_and_compose_fine_tune_name_the_skills_they_are_about(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "64").exit_code == 0
    assert invoke(db, "train", "p3", "--episodes", "1", "--steps", "64").exit_code == 0
    r = invoke(db, "evaluate", "1", "--on", "C1", "--trials", "1", "--episodes", "1", "--steps", "20")
    assert r.exit_code == 0 and r.output.startswith("skill 1 (p1's) on C1's reward in Test_Arena_4:"), r.output
    r = invoke(db, "compose", "C1", "--fine-tune", "1", "--steps", "64")
    assert r.exit_code == 0, r.output
    done = json.loads(r.stdout.splitlines()[-1])
    assert done == {"task": "C1", "skill": 4, "composed": 3}
    assert "from p1 skill 1, p3 skill 2: skill 3; fine-tuned it for 1 episode of 64 steps: skill 4" in r.output
    assert "an OR" in invoke(db, "solve", "--help").output


@pytest.mark.parametrize("args", [["report"], ["report", "--json"], ["show", "p1"], ["solve", "C1"],
                                  ["solve", "nope", "--target", "0.9"], ["evaluate", "p1"],
                                  ["compose", "C1", "--method", "nope"]])
def test_reading_or_a_refusal_on_a_path_with_no_knowledge_base_makes_no_file(tmp_path, args):
    r = invoke(tmp_path / "kb.db", *args)
    assert r.exit_code in (0, 2), r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["train", "p1", "--seed", "3000000000"],
                                  ["train", "p1", "--seed", "2147483647", "--trials", "2"],
                                  ["evaluate", "p1", "--seed", str(2**63)],
                                  ["solve", "p1", "--target", "0.9", "--seed", str(2**31)],
                                  ["train", "p1", "--episodes", "100000", "--steps", "100000"]])
def test_a_seed_or_budget_beyond_what_the_database_holds_is_refused_before_training(tmp_path, args):
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "32").exit_code == 0
    before = snapshot(tmp_path)
    r = invoke(db, *args)
    assert r.exit_code == 2 and snapshot(tmp_path) == before, r.output
    assert "2147483647" in r.output.replace(",", "") or "knowledge base stores" in r.output


def test_the_python_api_refuses_such_a_seed_too(tmp_path):
    lib = lifelong.Library(str(tmp_path / "kb.db"))
    with pytest.raises(lifelong.InputError, match="a seed is a whole number from 0 to 2,147,483,647"):
        lib.train("p1", budget=Budget(1, 32), seed=2**63, executor="inline")


def test_long_commands_say_what_they_are_doing_when_stderr_is_a_log(tmp_path, monkeypatch):
    from lifelong.cli import main

    monkeypatch.setattr(main, "HEARTBEAT_S", 0.01)  # stderr is not a terminal here: a line every 10 ms
    db = tmp_path / "kb.db"
    r = invoke(db, "train", "p1", "--episodes", "4", "--steps", "2000", "--trials", "2", "--executor", "inline")
    assert r.exit_code == 0 and "train p1: still running" in r.output and " of 2 runs done" in r.output, r.output
    r = invoke(db, "compose", "C1", "--train-missing", "--episodes", "8", "--steps", "2000")
    assert r.exit_code == 0 and "compose C1: still running" in r.output, r.output
    r = invoke(db, "solve", "C3", "--target-reward", "-1e9", "--constituent-episodes", "4",
               "--constituent-steps", "2000")
    assert r.exit_code == 0 and "solve C3: still running" in r.output and "training steps spent" in r.output, r.output


def test_composing_the_same_skills_again_returns_the_stored_skill_whose_record_matches_its_network(tmp_path):
    db = tmp_path / "kb.db"
    lib = lifelong.Library(str(db))
    p1, p3 = lib.train_many(["p1", "p3"], Budget(1, 64), executor="inline")
    first = lib.compose_skills("C1", [p1, p3], "ensemble")
    assert lib.compose_skills("C1", [p1, p3], "ensemble") == first
    assert lib.compose_skills("C1", [p3, p1], "ensemble") != first  # another order is another network
    assert lib.compose_skills("C1", [p1, p3], "1") != first
    info = lib.skill_info(first)
    assert info.hyperparameters["hidden"] == info.architecture["hidden"] == 64  # two networks of 32, side by side
    count = lib.store.skill_count()
    r = invoke(db, "compose", "C1", "--skill", f"p1={p1}", "--skill", f"p3={p3}", "--method", "ensemble")
    assert r.exit_code == 0 and f"skill {first}" in r.output and lib.store.skill_count() == count


def test_composing_skills_of_different_learners_says_whose_configuration_the_skill_keeps(tmp_path):
    from lifelong.agents.config import PPOConfig

    lib = lifelong.Library(str(tmp_path / "kb.db"))
    (p1,) = lib.train("p1", budget=Budget(1, 256), config=A2CConfig(robots=4, n_steps=4), executor="inline")
    (p3,) = lib.train("p3", budget=Budget(1, 256), config=PPOConfig(robots=4, n_steps=8, batch_size=16, n_epochs=1),
                      executor="inline")
    with pytest.warns(UserWarning, match=r"different learners \(a2c, ppo\); the composed skill keeps the first "
                                         r"constituent's configuration \(a2c\)"):
        composed = lib.compose_skills("C1", [p1, p3], "1")
    assert lib.skill_info(composed).hyperparameters.get("learner", "a2c") == "a2c"


def test_a_stop_during_solves_training_exits_with_the_signals_code_not_as_a_failure(tmp_path, monkeypatch):
    def stopped(*args, **kwargs):
        raise lifelong.Interrupted("training interrupted; 0 finished runs stored, 1 checkpoint left")

    monkeypatch.setattr(lifelong.rooms.solve.Solver, "solve_task", stopped)
    r = invoke(tmp_path / "kb.db", "solve", "C1", "--target", "0.9")
    assert r.exit_code == 130 and r.output.startswith("interrupted: training interrupted"), r.output
