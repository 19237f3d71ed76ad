"""The TurtleBot3 Burger end to end: its tasks train (PPO, Gaussian head), compose, evaluate and run an
experiment; and every refusal the second robot brings, each one line, exit 2, the knowledge base unchanged."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lifelong import Budget, FineTuneRun, Library
from lifelong.agents.spec import LOG_STD
from lifelong.errors import InputError
from lifelong.experiments import SCALES
from lifelong.tasks import builtin_tasks, conjunction, primitive
from tests.helpers import invoke, snapshot, tiny_scale

TINY = Budget(1, 2048)  # one PPO rollout of 32 robots x 64 steps


@pytest.fixture(scope="module")
def burger_lib(tmp_path_factory):
    lib = Library(str(tmp_path_factory.mktemp("burger") / "kb.db"))
    lib.train_many(["b1", "b3"], TINY, executor="inline")
    yield lib
    lib.close()


def test_burger_skills_are_ppo_gaussian_networks_of_two_hidden_layers(burger_lib):
    skill = burger_lib.store.latest_skill_id("b1")
    policy = burger_lib.policy(skill)
    assert LOG_STD in policy.actor and policy.robot == "turtlebot3-burger"
    shapes = sorted(tuple(v.shape) for k, v in policy.actor.items() if k.endswith("weight"))
    assert shapes == [(2, 64), (64, 38), (64, 64)]


def test_compose_and_evaluate_a_burger_compound(burger_lib):
    composed = burger_lib.compose("B1", method="1")
    result = burger_lib.evaluate(composed, trials=2, episodes=1, steps=50)
    assert result.arena == "Burger_Test_Arena" and np.isfinite(result.mean_reward_per_episode)
    with pytest.raises(InputError, match="does not compose skills with continuous actions"):
        burger_lib.compose("B1", method="arbitration")


def test_drawn_actions_are_evaluated_and_stored_apart_from_the_mean(burger_lib):
    """``evaluate(..., deterministic=False)`` (``--actions drawn``) scores the skill drawing its actions, and
    its evaluation is stored apart: a lookup for the mean's never returns it, nor the reverse."""
    skill = burger_lib.store.latest_skill_id("b1")
    kw = {"trials": 2, "episodes": 1, "steps": 40, "seed": 7}
    mean = burger_lib.evaluate(skill, **kw)
    drawn = burger_lib.evaluate(skill, **kw, deterministic=False)
    assert drawn.per_trial != mean.per_trial
    again = burger_lib.evaluate(skill, **kw, deterministic=False)
    assert again.per_trial == drawn.per_trial  # each trial's noise comes from its own seed
    found = {d: burger_lib.stored_evaluation(skill, "b1", mean.arena, 1, 40, [7, 8], d) for d in (True, False)}
    assert [np.mean(t) for t in found[True]] == pytest.approx(mean.per_trial)
    assert [np.mean(t) for t in found[False]] == pytest.approx(drawn.per_trial)
    shown = {e.draws for e in burger_lib.store.skill_info(skill).evaluations if e.steps == 40}
    assert shown == {"per-trial", "per-trial+gaussian-drawn"}  # `lifelong show` says which is which


def test_cli_evaluate_takes_actions_drawn_and_refuses_other_actions(tmp_path):
    import json

    db = tmp_path / "kb.db"
    with Library(str(db)) as lib:
        lib.train_many(["b1"], TINY, executor="inline")
    r = invoke(db, "evaluate", "b1", "--actions", "drawn", "--trials", "2", "--episodes", "1", "--steps", "30",
               "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["trials"] == 2
    before = snapshot(tmp_path)
    for args in (("evaluate", "b1", "--actions", "sideways"), ("solve", "b1", "--actions", "mode"),
                 ("experiment", "stream", "--robot", "turtlebot3-burger", "--actions", "median")):
        r = invoke(db, *args)
        assert r.exit_code == 2 and "--actions must be mean" in r.output and "Traceback" not in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1, r.output
    assert snapshot(tmp_path) == before


def test_a_burger_skill_is_refused_in_an_e_puck_arena(burger_lib):
    skill = burger_lib.store.latest_skill_id("b1")
    with pytest.raises(InputError, match="a skill of the turtlebot3-burger cannot act in an arena of the e-puck"):
        burger_lib.evaluate(skill, arena="Test_Arena_4", trials=1, episodes=1, steps=10)


def test_a_task_reading_a_sensor_its_robot_lacks_is_refused(tmp_path):
    with pytest.raises(InputError, match="the turtlebot3-burger carries no sensor that provides them"):
        primitive("bad", "lifelong.profiles.burger:avoid_obstacles", ["pFR"], "Burger_Training_Arena_1",
                  "Burger_Test_Arena")
    with pytest.raises(InputError, match="a task's arenas are for one robot"):
        primitive("bad", "lifelong.profiles.burger:avoid_obstacles", ["l00"], "Burger_Training_Arena_1", "Test_Arena_4")


def test_an_and_of_two_robots_tasks_is_refused():
    with pytest.raises(InputError, match="an AND of tasks of different robots"):
        conjunction("mixed", [builtin_tasks()["p1"], builtin_tasks("turtlebot3-burger")["b1"]])


def test_cli_refusals_leave_the_knowledge_base_byte_identical(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "add-task", "p9", "--reward", "lifelong.rewards:avoid_obstacles", "--features", "pFR",
                  "--arena", "Training_Arena_1").exit_code == 0
    before = snapshot(tmp_path)
    for args, message in (
            (("add-task", "x1", "--reward", "lifelong.profiles.burger:avoid_obstacles", "--features", "pFR", "--arena",
              "Burger_Training_Arena_1"), "carries no sensor that provides them"),
            (("add-task", "x2", "--and", "p9", "--and", "b1"), "an AND of tasks of different robots"),
            (("experiment", "table3", "--robot", "hexapod"), "unknown robot 'hexapod'"),
            (("bench", "env", "--robot", "turtlebot3-burger", "--arena", "Test_Arena_4"), "not both"),
            (("train", "b1", "--arena", "Test_Arena_4", "--steps", "100"), "b1 is a task of the turtlebot3-burger"),
            (("train", "p9", "--arena", "Burger_Test_Arena", "--steps", "100"), "p9 is a task of the e-puck"),
            # refused before --train-missing trains b1 and b3 for it
            (("compose", "B1", "--method", "arbitration", "--train-missing"), "does not compose skills with")):
        r = invoke(db, *args)
        assert r.exit_code == 2 and message in r.output and "Traceback" not in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1, r.output
    assert snapshot(tmp_path) == before


@pytest.mark.slow
def test_table3_runs_on_the_burger(tmp_path, monkeypatch):
    monkeypatch.setitem(SCALES, "tiny", tiny_scale(steps=2048, test_steps=20))
    from lifelong.experiments import table3

    with Library(str(tmp_path / "kb.db")) as lib:
        result = table3(lib, "tiny", executor="inline", robot="turtlebot3-burger")
    assert result["robot"] == "turtlebot3-burger" and result["scale"]["name"] == "tiny-turtlebot3-burger"
    assert [r["task"] for r in result["rows"]] == ["B1", "B2", "B3", "B4"]
    refused = result["rows"][0]["refused"]
    assert {"arbitration", "arbitration-hard", "and-min", "m1-matched"} <= set(refused)
    assert {"m1", "m2", "ensemble", "task-arithmetic", "poe"} <= set(result["rows"][0]["variants"])


@pytest.mark.slow
def test_stable_baselines3_ppo_trains_on_the_registered_burger_env():
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    import lifelong  # noqa: F401  (registers the ids)

    task = builtin_tasks("turtlebot3-burger")["b1"]
    env = gym.make("lifelong/Burger_Training_Arena_1-v0", reward_fn=task.reward_function(), max_episode_steps=200)
    model = sb3.PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (2,)


@pytest.mark.slow
def test_the_stream_and_the_limit_run_on_the_burger(tmp_path, monkeypatch):
    monkeypatch.setitem(SCALES, "tiny", tiny_scale(steps=2048, test_steps=20))
    from lifelong.experiments import figures, limit, markdown, stream, with_actions

    (tmp_path / "s.toml").write_text('name = "short"\ntasks = ["b1", "b3", "B1"]\n')
    (tmp_path / "l.toml").write_text('name = "two"\nprimitives = ["b1", "b3"]\narena = "Burger_Test_Arena"\n'
                                     'operators = ["1", "product-of-experts"]\n')
    with Library(str(tmp_path / "kb.db")) as lib:
        result = stream(lib, "tiny", "inline", path=tmp_path / "s.toml")
        assert result["robot"] == "turtlebot3-burger" and [r["task"] for r in result["rows"]] == ["b1", "b3", "B1"]
        with pytest.raises(InputError, match="its tasks are for the turtlebot3-burger, not the e-puck"):
            stream(lib, "tiny", "inline", path=tmp_path / "s.toml", robot="e-puck")
        bounded = limit(lib, "tiny", "inline", path=tmp_path / "l.toml")
        # --actions drawn: the checks and tests draw, so solve's runs are stored apart; the references are shared
        monkeypatch.setitem(SCALES, "tiny-drawn", replace(SCALES["tiny"], deterministic=False))
        drawn = stream(lib, with_actions("tiny", "drawn"), "inline", path=tmp_path / "s.toml")
        assert drawn["scale"]["deterministic"] is False and drawn["scale"]["name"] == result["scale"]["name"]
        assert [r["steps"]["full"] for r in drawn["rows"]] == [r["steps"]["full"] for r in result["rows"]]
        assert lib.skill_id_by_tag("tiny-turtlebot3-burger/stream-short-drawn/scratch/t0/0-b1/0-scratch")
        assert drawn["rows"][0]["test"]["reference"] != result["rows"][0]["test"]["reference"]  # tested drawing
        assert "Gaussian skills drawing their actions" in markdown(drawn)
        assert [p.name for p in figures(drawn, tmp_path)] == ["stream_short_tiny-turtlebot3-burger-drawn.png"]
    assert bounded["robot"] == "turtlebot3-burger" and [r["task"] for r in bounded["rows"]] == ["B1"]
    (tmp_path / "m.toml").write_text('name = "short-min"\ntasks = ["b1", "b3", "B1-min"]\n')  # no partial credit
    with Library(str(tmp_path / "kb.db")) as lib:
        by_min = stream(lib, "tiny", "inline", path=tmp_path / "m.toml")
        assert lib.task("B1-min").and_reward == "min"
    assert by_min["rows"][2]["check_random"] < result["rows"][2]["check_random"]  # the min is never above the mean


def test_fine_tuning_fractions_are_said_as_the_steps_ppo_trains():
    """PPO trains whole rollouts of 2,048 steps: at the quick scale 1 % and 2 % of 100,000 steps would both be
    one rollout, so the table keeps one column for them, headed by the share trained."""
    from lifelong.experiments.finetune import FRACTIONS, _distinct
    from lifelong.experiments.scales import scale_named

    s = scale_named("quick", robot="turtlebot3-burger")
    kept, shares = _distinct(FRACTIONS, 100_000, s.config)
    assert kept == [0.02, 0.04, 0.06, 0.1] and shares == [0.02048, 0.04096, 0.06144, 0.1024]
    assert _distinct(FRACTIONS, 1_000_000, s.config)[0] == list(FRACTIONS)


@pytest.mark.slow
def test_table2_and_the_fine_tuning_cost_run_on_the_burger(tmp_path, monkeypatch):
    monkeypatch.setitem(SCALES, "tiny", tiny_scale(steps=2048, test_steps=20))
    from lifelong.experiments import finetune_cost, markdown, table2

    with Library(str(tmp_path / "kb.db")) as lib:
        primitives = table2(lib, "tiny", executor="inline", robot="turtlebot3-burger")
        cost = finetune_cost(lib, "tiny", executor="inline", robot="turtlebot3-burger", fractions=(0.5,))
    assert [r["task"] for r in primitives["rows"]] == ["b1", "b1", "b2", "b2", "b3", "b3"]
    assert "Burger_Test_Arena" in markdown(primitives)
    assert cost["starts"] == ["m1", "ensemble", "task-arithmetic", "poe"] and cost["variant"] == "-own"


def test_a_fresh_process_resolves_the_burgers_rewards():
    """A stored Burger task names lifelong.profiles.burger's rewards; a process that never built the Burger's tasks must
    still resolve them (evaluating a stored b1 in a new `lifelong` process did not)."""
    import subprocess
    import sys

    code = ("from lifelong.tasks import resolve_reward; "
            "print(resolve_reward('lifelong.profiles.burger:avoid_black').__name__)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "avoid_black", r.stderr


def test_a_burger_skill_fine_tunes_with_its_own_settings_by_default(burger_lib):
    """FEW_ROBOTS (4 robots at lr 0.005) was measured for the e-puck's A2C skills; a PPO skill keeps its own."""
    tuned = burger_lib.compose("B1", method="1", fine_tune=TINY)
    job = burger_lib.trainer.fine_tune_job(FineTuneRun(tuned, TINY))
    assert job.config.learner == "ppo" and job.config.learning_rate == 3e-4 and job.config.robots == 32
