import numpy as np
import pytest
import torch

from lifelong.agents.a2c import A2C
from lifelong.agents.config import A2CConfig, Budget
from lifelong.errors import InputError, Interrupted, TrainingFailed
from lifelong.representation import features_for
from lifelong.tasks import builtin_tasks

TINY = A2CConfig(robots=4, n_steps=5)


def make(task="p1", seed=0, reward=None):
    t = builtin_tasks()[task]
    return A2C(reward or t.reward_function(), t.arena(), features_for(1, t.features), TINY, seed=seed)


def test_same_seed_identical_weights():
    a, b = make(seed=3).learn(Budget(2, 200)), make(seed=3).learn(Budget(2, 200))
    for k in a.actor:
        assert torch.equal(a.actor[k], b.actor[k])
    assert a.episode_rewards == b.episode_rewards
    c = make(seed=4).learn(Budget(2, 200))
    assert not all(torch.equal(a.actor[k], c.actor[k]) for k in a.actor)


def test_progress_callback_and_episode_rewards():
    seen = []
    result = make().learn(Budget(3, 100), callback=lambda e, n, r: seen.append((e, n)))
    assert seen == [(1, 3), (2, 3), (3, 3)] and len(result.episode_rewards) == 3


def test_nan_reward_fails_the_run():
    def nan_reward(readings):
        return np.full(len(readings.state), np.nan)

    with pytest.raises(TrainingFailed):
        make(reward=nan_reward).learn(Budget(1, 100))


@pytest.mark.parametrize("episodes,steps", [(0, 10), (5, 0), (-1, 5)])
def test_bad_budget(episodes, steps):
    with pytest.raises(InputError):
        Budget(episodes, steps)


def test_ctrl_c_checkpoints_and_resumes(tmp_path, monkeypatch):
    ckpt = tmp_path / "run.safetensors"
    agent = make()
    calls = {"n": 0}

    def interrupt(e, n, r):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as info:
        agent.learn(Budget(4, 100), callback=interrupt, checkpoint=ckpt)
    assert info.value.checkpoint == str(ckpt) and ckpt.exists()
    restored = make()
    restored.resume_from(ckpt)  # the optimizer's moments come back with the weights
    assert restored.optimizer.steps == agent.optimizer.steps > 0
    np.testing.assert_array_equal(restored.optimizer.v, agent.optimizer.v)
    resumed = make().learn(Budget(4, 100), checkpoint=ckpt)
    assert len(resumed.episode_rewards) == 4


def interrupted(agent, monkeypatch, at_update: int, budget, checkpoint, logger=None) -> None:
    """Run ``agent`` until a Ctrl-C arrives during its ``at_update``-th update (it leaves ``checkpoint``)."""
    calls, train = {"n": 0}, agent.train

    def train_then_interrupt(rollout):
        calls["n"] += 1
        if calls["n"] == at_update:
            raise KeyboardInterrupt
        return train(rollout)

    monkeypatch.setattr(agent, "train", train_then_interrupt)
    with pytest.raises(Interrupted):
        agent.learn(budget, checkpoint=checkpoint, logger=logger)


@pytest.mark.parametrize("interrupt_at_update", [3, 6])  # inside the first episode, inside the second
def test_interrupted_and_resumed_run_equals_the_uninterrupted_one(tmp_path, monkeypatch, interrupt_at_update):
    budget = Budget(3, 80)  # 4 robots x 5 steps: 4 updates per episode
    whole = make().learn(budget)
    ckpt = tmp_path / "run.safetensors"
    interrupted(make(), monkeypatch, interrupt_at_update, budget, ckpt)
    from safetensors import safe_open

    with safe_open(str(ckpt), "pt") as f:
        before = float(f.metadata()["elapsed"])
    resumed = make().learn(budget, checkpoint=ckpt)
    assert resumed.wall_time > before > 0  # the stored wall time covers the interrupted part too
    assert resumed.episode_rewards == whole.episode_rewards
    for name in whole.actor:
        torch.testing.assert_close(resumed.actor[name], whole.actor[name], rtol=0, atol=0)
        torch.testing.assert_close(resumed.critic[name], whole.critic[name], rtol=0, atol=0)


def test_stable_baselines3_a2c_trains_on_the_single_env():
    sb3 = pytest.importorskip("stable_baselines3")
    from lifelong.arenas import EPuckEnv

    env = EPuckEnv("Training_Arena_1", reward_fn=builtin_tasks()["p1"].reward_function(), max_episode_steps=100)
    from stable_baselines3.common.logger import Logger

    model = sb3.A2C("MlpPolicy", env, n_steps=5, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # the default one leaves an SB3-<date> folder in the temp directory
    model.learn(total_timesteps=200)
    action, _ = model.predict(env.reset(seed=0)[0])
    assert 0 <= int(action) < 3
