import csv

import pytest
import torch

from lifelong.agents.config import Budget
from lifelong.agents.logger import CSVLogger, EpisodeRecord, TensorBoardLogger, UpdateRecord, run_logger
from tests.lifelong.test_a2c import interrupted, make


def rows(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_every_update_and_episode_is_logged_and_weights_do_not_change(tmp_path):
    budget = Budget(3, 80)  # 4 robots x 5 steps: 4 updates per episode
    logger = CSVLogger(tmp_path)
    logged = make().learn(budget, logger=logger)
    logger.close()
    plain = make().learn(budget)
    for name in plain.actor:
        assert torch.equal(logged.actor[name], plain.actor[name])
    updates, episodes = rows(tmp_path / "updates.csv"), rows(tmp_path / "episodes.csv")
    assert [int(r["update"]) for r in updates] == list(range(1, 13))
    assert [int(r["steps"]) for r in updates][-1] == 12 * 20 and {r["episode"] for r in updates} == {"1", "2", "3"}
    assert all(float(r["entropy"]) > 0 and float(r["learning_rate"]) == 0.01 for r in updates)
    assert [float(r["reward"]) for r in episodes] == plain.episode_rewards
    assert all(float(r["steps_per_s"]) > 0 for r in episodes)


@pytest.mark.parametrize("interrupt_at_update", [3, 6])
def test_a_resumed_run_logs_what_the_uninterrupted_one_does(tmp_path, monkeypatch, interrupt_at_update):
    budget = Budget(3, 80)
    whole = CSVLogger(tmp_path / "whole")
    make().learn(budget, logger=whole)
    whole.close()
    ckpt, first = tmp_path / "run.safetensors", CSVLogger(tmp_path / "resumed")
    interrupted(make(), monkeypatch, interrupt_at_update, budget, ckpt, first)
    first.close()
    second = CSVLogger(tmp_path / "resumed")
    make().learn(budget, checkpoint=ckpt, logger=second)
    second.close()
    for name in ("updates.csv", "episodes.csv"):
        ours, theirs = rows(tmp_path / "resumed" / name), rows(tmp_path / "whole" / name)
        assert [r["episode"] for r in ours] == [r["episode"] for r in theirs]
        if name == "updates.csv":
            assert ours == theirs


def test_tensorboard_events_hold_each_episodes_scalars(tmp_path):
    pytest.importorskip("tensorboard", reason="the 'tensorboard' extra is not installed")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logger = TensorBoardLogger(tmp_path)
    logger.resume(0)
    for episode in (1, 2):
        for u in range(2):
            logger.update(UpdateRecord(episode, u, 10, 1.0 * episode, 2.0, 0.5, float("nan"), 0.01))
        logger.episode(EpisodeRecord(episode, 20 * episode, 3.0 * episode, 100.0))
    logger.close()
    events = EventAccumulator(str(tmp_path))
    events.Reload()
    assert [e.value for e in events.Scalars("train/policy_loss")] == [1.0, 2.0]
    assert [e.value for e in events.Scalars("rollout/ep_rew")] == [3.0, 6.0]
    assert [e.step for e in events.Scalars("time/fps")] == [1, 2]
    resumed = TensorBoardLogger(tmp_path)  # resumed after episode 1: episode 2 is written again
    resumed.resume(1)
    resumed.episode(EpisodeRecord(2, 40, 7.0, 100.0))
    resumed.close()
    events = EventAccumulator(str(tmp_path))
    events.Reload()
    assert [(e.step, e.value) for e in events.Scalars("rollout/ep_rew")] == [(1, 3.0), (2, 7.0)]


def test_run_logger_writes_tensorboard_too_when_it_is_installed(tmp_path):
    pytest.importorskip("tensorboard", reason="the 'tensorboard' extra is not installed")
    logger = run_logger(tmp_path)
    make().learn(Budget(1, 40), logger=logger)
    logger.close()
    assert (tmp_path / "updates.csv").exists() and list(tmp_path.glob("events.out.tfevents.*"))
