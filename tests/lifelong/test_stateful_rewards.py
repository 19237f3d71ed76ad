"""Rewards that see the world and remember: reset(mask), privileged facts, checkpoints, refusals."""

import numpy as np
import pytest
import torch
from lifelong.arenas import EPuckVectorEnv

from lifelong import InputError, StatefulReward, primitive
from lifelong.agents.a2c import A2C
from lifelong.agents.config import A2CConfig, Budget
from lifelong.measure.trials import RANDOM, evaluate_trials
from lifelong.representation import features_for
from tests.lifelong.test_a2c import interrupted


class Wander(StatefulReward):
    """Reward for distance from where the robot was last reset (privileged pose); counts its resets."""

    def reset(self, mask: np.ndarray) -> None:
        if not hasattr(self, "origin") or len(self.origin) != len(mask):
            self.origin, self.resets = np.zeros((len(mask), 2)), np.zeros(len(mask), np.int64)
        self.pending = mask.copy()
        self.resets += mask

    def __call__(self, readings) -> np.ndarray:
        pose = readings.facts.pose
        self.origin[self.pending] = pose[self.pending, :2]
        self.pending[:] = False
        return np.minimum(np.hypot(*(pose[:, :2] - self.origin).T), 1.0) - 0.5


class FlatState(StatefulReward):
    def reset(self, mask):
        self.total = np.zeros(3)  # not one row per robot

    def __call__(self, readings):
        return np.zeros(len(readings.state))


def nan_later(readings):
    return np.where(readings.facts.steps > 5, np.nan, 0.0)


def wander_task():
    return primitive("wander", Wander, ["pFR", "pFL"], "Training_Arena_1")


def test_reset_is_told_which_robots_were_reset_and_facts_count_steps():
    reward = Wander()
    env = EPuckVectorEnv(3, "Training_Arena_1", reward_fn=reward, max_episode_steps=4)
    env.reset(seed=0)
    assert reward.resets.tolist() == [1, 1, 1]
    for _ in range(4):
        env.step(np.ones(3, np.int64))
    assert reward.resets.tolist() == [2, 2, 2]
    assert env.last_readings.facts.steps.tolist() == [4, 4, 4]
    assert env.world.steps.tolist() == [0, 0, 0]


def test_each_environment_gets_its_own_reward_instance():
    task = wander_task()
    assert task.reward_function() is not task.reward_function()


def test_same_seed_identical_weights_and_resume_equals_the_uninterrupted_run(tmp_path, monkeypatch):
    task, config = wander_task(), A2CConfig(robots=4, n_steps=5)

    def make():
        return A2C(task.reward_function(), task.arena(), features_for(1, task.features), config, seed=2)

    budget = Budget(3, 80)
    whole, again = make().learn(budget), make().learn(budget)
    ckpt = tmp_path / "run.safetensors"
    interrupted(make(), monkeypatch, 6, budget, ckpt)
    resumed = make().learn(budget, checkpoint=ckpt)
    assert resumed.episode_rewards == whole.episode_rewards == again.episode_rewards
    for name in whole.actor:
        torch.testing.assert_close(resumed.actor[name], whole.actor[name], rtol=0, atol=0)


def test_a_state_of_the_wrong_shape_is_refused_at_registration():
    with pytest.raises(InputError, match="state 'total' has shape \\(3,\\).*one row per robot"):
        primitive("flat", FlatState, ["pFR"], "Training_Arena_1")


def test_a_class_that_is_not_a_stateful_reward_is_refused():
    class Plain:
        pass

    with pytest.raises(InputError, match="must subclass lifelong.StatefulReward"):
        primitive("plain", Plain, ["pFR"], "Training_Arena_1")


def test_a_reward_turning_nan_during_evaluation_is_a_clear_error():
    from lifelong.arenas import load_arena

    with pytest.raises(InputError, match="NaN or inf during evaluation"):
        evaluate_trials([RANDOM], nan_later, load_arena("Training_Arena_1"), episodes=1, steps=20)
