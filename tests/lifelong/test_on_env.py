"""Our learners on Gymnasium environments of anyone's: A2C.on_env / PPO.on_env take any vector env with a flat
Box observation and Discrete or Box actions (docs/api.md, "Learners on your own environment")."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from lifelong import A2C, PPO, A2CConfig, Budget, InputError, PPOConfig


def vector(name: str, n: int = 8, mode=gym.vector.AutoresetMode.SAME_STEP):
    return gym.make_vec(name, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode})


def mean_episode_length(learner: A2C, steps: int = 1500) -> float:
    env = vector("CartPole-v1", 4)
    obs, _ = env.reset(seed=123)
    lengths, running = [], np.zeros(env.num_envs)
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(learner._actor_np(obs.astype(np.float32)).argmax(axis=1))
        running += 1
        for i in np.flatnonzero(terminated | truncated):
            lengths.append(running[i])
            running[i] = 0
    return float(np.mean(lengths)) if lengths else float(steps)


def test_a2c_learns_cartpole_from_a_gymnasium_vector_env():
    learner = A2C.on_env(vector("CartPole-v1"), A2CConfig(learning_rate=0.001, gamma=0.99, entropy_coef=0.0,
                                                          hidden=64, n_steps=5), seed=0)
    assert learner.config.robots == 8  # its sub-environments are the robots
    before = mean_episode_length(learner)
    result = learner.learn(Budget(10, 10_000))
    after = mean_episode_length(learner)
    assert result.steps == 100_000 and before < 20 and after > 3 * before, (before, after)


def test_ppo_acts_in_a_box_action_space_clipped_to_it():
    learner = PPO.on_env(vector("Pendulum-v1", 4), PPOConfig(hidden=(16,)), seed=1)
    result = learner.learn(Budget(1, 1024))
    assert learner.continuous and result.actor["log_std"].shape == (1,) and len(result.episode_rewards) == 1
    again = PPO.on_env(vector("Pendulum-v1", 4), PPOConfig(hidden=(16,)), seed=1).learn(Budget(1, 1024))
    assert all(np.array_equal(result.actor[k], again.actor[k]) for k in result.actor)  # a seed is a run


def test_what_the_learner_cannot_train_on_is_refused():
    with pytest.raises(InputError, match="autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP"):
        A2C.on_env(vector("CartPole-v1", 2, gym.vector.AutoresetMode.NEXT_STEP))
    with pytest.raises(InputError, match="features names 3 columns; the observation has 4"):
        A2C.on_env(vector("CartPole-v1", 2), features=["a", "b", "c"])
    learner = A2C.on_env(vector("CartPole-v1", 2))
    with pytest.raises(InputError, match="trains without one"):
        learner.learn(Budget(1, 64), checkpoint="never-written.safetensors")
