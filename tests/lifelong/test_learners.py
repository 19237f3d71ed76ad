"""The learner seam: PPO beside A2C, learners by name, configurations stored and read back, a custom learner."""

import json

import numpy as np
import pytest
import torch
from lifelong.cli.main import app
from typer.testing import CliRunner

import lifelong
from lifelong.agents.a2c import A2C
from lifelong.agents.config import A2CConfig, Budget, PPOConfig
from lifelong.agents.learners import config_from_stored, learner_config, learner_for, learner_named
from lifelong.agents.ppo import PPO
from lifelong.errors import InputError
from lifelong.measure.trials import RANDOM, Policy, evaluate_trials
from lifelong.representation import features_for
from lifelong.tasks import builtin_tasks
from tests.lifelong.test_a2c import interrupted

TINY_PPO = PPOConfig(robots=4, n_steps=8, batch_size=8, n_epochs=2)


def make_ppo(seed=0, config=TINY_PPO):
    t = builtin_tasks()["p1"]
    return PPO(t.reward_function(), t.arena(), features_for(1, t.features), config, seed=seed)


def test_learners_are_named_by_their_configuration():
    assert learner_for(A2CConfig()) is A2C and learner_for(PPOConfig()) is PPO
    assert learner_config("ppo", n_steps=16, gamma=None) == PPOConfig(n_steps=16)
    with pytest.raises(InputError, match="unknown learner 'sac'"):
        learner_named("sac")
    with pytest.raises(InputError, match="PPO clip_range must be in"):
        PPOConfig(clip_range=1.5)


def test_stored_configurations_come_back_as_they_were():
    assert "learner" not in A2CConfig().stored()  # an A2C skill's record is what it always was
    assert config_from_stored(A2CConfig().stored()) == A2CConfig()
    assert config_from_stored(PPOConfig(hidden=(64, 64)).stored()) == PPOConfig(hidden=(64, 64))
    with pytest.raises(InputError, match="fields this version does not know: warp"):
        config_from_stored({**A2CConfig().stored(), "warp": 9})


def test_ppo_learns_p1_beyond_random():
    t = builtin_tasks()["p1"]
    result = make_ppo(config=PPOConfig(robots=16, n_steps=32)).learn(Budget(8, 5000))
    policy = Policy(result.actor, result.architecture, features_for(1, t.features))
    learned = evaluate_trials([policy] * 3, t.reward_function(), t.arena(), 1, 500, seed=777).mean
    random = evaluate_trials([RANDOM] * 3, t.reward_function(), t.arena(), 1, 500, seed=777).mean
    assert learned > random + 20, (learned, random)


@pytest.mark.parametrize("interrupt_at_update", [3, 7])
def test_an_interrupted_ppo_run_resumes_to_the_uninterrupted_weights(tmp_path, monkeypatch, interrupt_at_update):
    budget = Budget(3, 160)  # 4 robots x 8 steps: 5 rollouts per episode
    whole = make_ppo().learn(budget)
    ckpt = tmp_path / "run.safetensors"
    interrupted(make_ppo(), monkeypatch, interrupt_at_update, budget, ckpt)
    resumed = make_ppo().learn(budget, checkpoint=ckpt)
    assert resumed.episode_rewards == whole.episode_rewards
    for name in whole.actor:
        torch.testing.assert_close(resumed.actor[name], whole.actor[name], rtol=0, atol=0)


def test_train_ppo_from_the_cli_and_fine_tune_it_with_its_own_learner(tmp_path):
    db = str(tmp_path / "kb.db")
    r = CliRunner().invoke(app, ["--db", db, "train", "p1", "--learner", "ppo", "--episodes", "1", "--steps",
                                 "512", "--executor", "inline"])
    assert r.exit_code == 0, r.output
    skill = json.loads(r.stdout.splitlines()[-1])["skills"][0]
    lib = lifelong.Library(db)
    assert lib.skill_info(skill).hyperparameters["learner"] == "ppo"
    assert lib.store.starting_point(skill).config.learner == "ppo"
    tuned = lib.fine_tune(skill, Budget(1, 256))
    assert lib.skill_info(tuned).hyperparameters["learner"] == "ppo"
    r = CliRunner().invoke(app, ["--db", db, "train", "p1", "--learner", "sac"])
    assert r.exit_code == 2 and "unknown learner 'sac'" in r.output


class Greedy(A2C):
    """A custom learner: A2C that never explores past its first update (only to show the seam)."""


def test_a_custom_learner_registers_and_trains_by_name(tmp_path):
    from dataclasses import dataclass
    from typing import ClassVar

    @dataclass(frozen=True)
    class GreedyConfig(A2CConfig):
        learner: ClassVar[str] = "greedy-test"
        entropy_coef: float = 0.0

    lifelong.register_learner(Greedy, GreedyConfig)
    try:
        lib = lifelong.Library(str(tmp_path / "kb.db"))
        (skill,) = lib.train("p1", budget=Budget(1, 128), config=GreedyConfig(robots=4, n_steps=4), executor="inline")
        assert lib.skill_info(skill).hyperparameters["learner"] == "greedy-test"
        assert isinstance(lib.store.starting_point(skill).config, GreedyConfig)
        assert np.isfinite(lib.evaluate(skill, trials=1, episodes=1, steps=20).mean_reward_per_episode)
    finally:
        lifelong.LEARNERS.pop("greedy-test")


def test_refusals_of_the_learner_issue(tmp_path):
    db = str(tmp_path / "kb.db")
    for args, message in ((["train", "p1", "--learner", "nope"], "unknown learner 'nope'"),
                          (["train", "p1", "--hidden", "0"], "hidden must be a width >= 1"),
                          (["train", "p1", "--hidden", "16", "--hidden", "0"], "hidden must be a width >= 1"),
                          (["train", "b1", "--hidden", "0"], "PPO hidden must be a width >= 1")):
        r = CliRunner().invoke(app, ["--db", db, *args])
        assert r.exit_code == 2 and message in r.output and "Traceback" not in r.output, r.output
    from lifelong.agents.networks import initial_networks
    from lifelong.agents.spec import gaussian

    actor, critic = initial_networks(features_for(1, builtin_tasks()["p1"].features), 8, 0,
                                     gaussian(2, [-1, -1], [1, 1]))
    t = builtin_tasks()["p1"]
    with pytest.raises(InputError, match="Gaussian head .* cannot train on the e-puck"):
        A2C(t.reward_function(), t.arena(), features_for(1, t.features), A2CConfig(hidden=8),
            init=(actor.state_dict(), critic.state_dict()))


def test_and_min_refuses_skills_of_different_learners(tmp_path):
    lib = lifelong.Library(str(tmp_path / "kb.db"))
    (p1,) = lib.train("p1", budget=Budget(1, 256), config=A2CConfig(robots=4, n_steps=4), executor="inline")
    (p3,) = lib.train("p3", budget=Budget(1, 256), config=PPOConfig(robots=4, n_steps=8, entropy_coef=0.01,
                                                                     batch_size=16, n_epochs=1), executor="inline")
    with pytest.raises(InputError, match="different learners \\(a2c, ppo\\)"):
        lib.compose_skills("C1", [p1, p3], "and-min")
    with pytest.warns(UserWarning, match="different learners"):  # which it says
        assert lib.compose_skills("C1", [p1, p3], "1") > 0  # averaging does not read the policies


def test_the_custom_learner_of_docs_api_md_trains_from_the_cli(tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    block = re.search(r"```python\n(# file: my_learner.py\n.*?)```", (root / "docs" / "api.md").read_text(), re.S)[1]
    assert len(block.strip().splitlines()) <= 30
    (tmp_path / "my_learner.py").write_text(block)
    exe = Path(sys.executable).with_name("lifelong")
    r = subprocess.run([str(exe), "--db", str(tmp_path / "kb.db"), "--plugin", "my_learner", "train", "p1",
                        "--learner", "noisy-a2c", "--episodes", "1", "--steps", "512", "--executor", "inline"],
                       cwd=tmp_path, env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tmp_path)}, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    skill = json.loads(r.stdout.splitlines()[-1])["skills"][0]
    assert lifelong.Library(str(tmp_path / "kb.db")).skill_info(skill).hyperparameters["learner"] == "noisy-a2c"


def test_the_reinforce_learner_in_docs_api_md_trains_and_stores_without_being_an_a2c(tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    block = re.search(r"```python\n(# file: my_reinforce.py\n.*?)```", (root / "docs" / "api.md").read_text(),
                      re.S)[1]
    (tmp_path / "my_reinforce.py").write_text(block)
    exe = Path(sys.executable).with_name("lifelong")
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tmp_path)}
    r = subprocess.run([str(exe), "--db", str(tmp_path / "kb.db"), "--plugin", "my_reinforce", "train", "p1",
                        "--learner", "reinforce", "--episodes", "2", "--steps", "512", "--executor", "inline"],
                       cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    skill = json.loads(r.stdout.splitlines()[-1])["skills"][0]
    lib = lifelong.Library(str(tmp_path / "kb.db"))
    assert lib.skill_info(skill).hyperparameters["learner"] == "reinforce"
    r = subprocess.run([str(exe), "--db", str(tmp_path / "kb.db"), "--plugin", "my_reinforce", "evaluate", "p1",
                        "--trials", "2", "--steps", "100"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "\nclass Reinforce:\n" in block  # a class of its own, no A2C
