"""The research scripts in studies/ still run (at a tiny scale): each backs a claim in docs/."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.helpers import tiny_scale

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"


def test_c2_tradeoff_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "c2_tradeoff.py"), "--episodes", "1", "--steps",
                        "512", "--seeds", "1", "--test-steps", "50"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "switch: p3 on black, else p2" in r.stdout and "C2 from scratch" in r.stdout
    assert "waits at black's edge" in r.stdout and "progress" in r.stdout


def test_ppo_against_sb3_runs():
    pytest.importorskip("stable_baselines3")
    r = subprocess.run([sys.executable, str(STUDIES / "ppo_vs_sb3.py"), "--tasks", "p1", "--seeds", "1", "--steps",
                        "2048", "--workers", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    row = next(line for line in r.stdout.splitlines() if line.startswith("| p1 |"))
    assert row.count("|") == 6 and "±" in row


def test_sweep_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "sweep.py"), "p1", "--episodes", "1", "--steps",
                        "256", "--seeds", "1", "--set", "robots=4,n_steps=4"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "defaults" in r.stdout and "robots=4, n_steps=4" in r.stdout


def test_c1_trap_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "c1_trap.py"), "--episodes", "1", "--steps", "256",
                        "--seeds", "1", "--gamma", "0.9", "--reward", "grow", "--robots", "2", "--test-steps", "100"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "reward grow, gamma 0.9" in r.stdout and "p1 alone" in r.stdout and "normalized" in r.stdout


def test_trap_spots_example_runs(tmp_path):
    from lifelong import Budget, Library, TrainRun

    lib = Library(str(tmp_path / "t.db"))
    lib.add_builtin_tasks()
    lib.train_tagged([TrainRun("x/C1/t0", "C1")], Budget(1, 256), executor="inline")
    r = subprocess.run([sys.executable, str(STUDIES / "trap_spots.py"), str(tmp_path / "t.db"), "x/C1",
                        "--trials", "1", "--robots", "2", "--steps", "300", "--stuck", "3"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "of 2 robots (1 skills x 2) stuck on black for 3 steps" in r.stdout
    missing = subprocess.run([sys.executable, str(STUDIES / "trap_spots.py"), str(tmp_path / "t.db"),
                              "nope"], capture_output=True, text=True)
    assert missing.returncode != 0 and "no skill tagged nope/t0" in missing.stderr


def _study(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, STUDIES / f"{name}.py")
    study = importlib.util.module_from_spec(spec)
    sys.modules[name] = study  # as a script's __main__ is: what its classes pickle by reference to
    spec.loader.exec_module(study)
    return study


def test_weight_matching_study_runs(tmp_path, monkeypatch, capsys):
    from lifelong import Library, experiments

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 256, 2, 1, 50))
    experiments.finetune_cost(Library(str(tmp_path / "t.db")), "tiny", executor="inline", starts=("1",),
                              fractions=(0.5,))
    monkeypatch.setattr(sys, "argv", ["weight_matching.py", str(tmp_path / "t.db"), "--scale", "tiny"])
    _study("weight_matching").main()
    out = capsys.readouterr().out
    assert "weight matching, different seeds" in out and "C4:" in out


def test_soft_m1_study_runs(tmp_path, monkeypatch, capsys):
    from lifelong import Library, composition, experiments

    monkeypatch.setattr(composition, "OPERATORS", dict(composition.OPERATORS))  # the study registers operators
    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 256, 2, 1, 50))
    experiments.finetune_cost(Library(str(tmp_path / "t.db")), "tiny", executor="inline", starts=("1",),
                              fractions=(0.5,))
    monkeypatch.setattr(sys, "argv", ["soft_m1.py", str(tmp_path / "t.db"), "--scale", "tiny", "--temperatures",
                                      "1", "2"])
    _study("soft_m1").main()
    out = capsys.readouterr().out
    assert "| m1-T1 |" in out and "| m1-T2 |" in out


def test_fine_tune_settings_study_runs(tmp_path, monkeypatch, capsys):
    from lifelong import experiments

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 2048, 2, 1, 50))
    monkeypatch.setattr(sys, "argv", ["fine_tune_settings.py", str(tmp_path / "t.db"), "--scale", "tiny",
                                      "--trials", "2", "--test-episodes", "1", "--settings", "default", "adam lr 1e-2",
                                      "critic warm-up", "advantages normalized", "hidden layer frozen",
                                      "32 fresh units", "PPO 4 epochs x 4 minibatches",
                                      "start at T 2", "m2 as the start"])
    study = _study("fine_tune_settings")
    study.main()
    out = capsys.readouterr().out
    assert "| m1, adam lr 1e-2 @ 2% |" in out and "| scratch @ 1% |" in out and "| m1, 32 fresh units @ 2% |" in out
    assert "| m2 @ 0% |" in out and "| m2 @ 2% |" in out
    import torch

    from lifelong import Library

    store = Library(str(tmp_path / "t.db")).store
    start = store.starting_point(store.skill_id_by_tag("tiny/C3/composed-m1/t0")).weights[0]
    frozen = store.starting_point(store.skill_id_by_tag("tiny/C3/ft-hidden layer frozen-2%/t0")).weights[0]
    widened = store.starting_point(store.skill_id_by_tag("tiny/C3/ft-32 fresh units-2%/t0"))
    assert torch.equal(frozen["0.weight"], start["0.weight"]) and torch.equal(frozen["0.bias"], start["0.bias"])
    assert not torch.equal(frozen["2.weight"], start["2.weight"])
    assert widened.config.hidden == 64 and widened.weights[0]["0.weight"].shape[0] == 64
    default, warm = (store.starting_point(store.skill_id_by_tag(f"tiny/C3/ft-{s}-2%/t0")).weights[1]
                     for s in ("default", "critic warm-up"))
    assert not torch.equal(default["0.weight"], warm["0.weight"])
    m2 = store.starting_point(store.skill_id_by_tag("tiny/C3/ft-m2 as the start-2%/t0"))
    assert "gL" not in m2.features and "c" in m2.features
    ppo = store.starting_point(store.skill_id_by_tag("tiny/C3/ft-PPO 4 epochs x 4 minibatches-2%/t0")).weights[0]
    assert not torch.equal(ppo["0.weight"], start["0.weight"])


def test_one_pass_of_sample_reuse_is_a2c():
    """PPO's surrogate at ratio 1 has A2C's gradient: one epoch of one batch gives A2C's weights, to the bit."""
    import numpy as np

    from lifelong.agents.a2c import A2C
    from lifelong.agents.config import A2CConfig, Budget
    from lifelong.representation import FULL, features_for
    from lifelong.tasks import builtin_tasks

    study = _study("fine_tune_settings")

    class OnePass(study.SampleReuse):
        EPOCHS = 1

    task = builtin_tasks()["C3"]
    features, config = features_for(FULL, task.features), A2CConfig(robots=4, n_steps=8)
    weights = []
    for cls in (A2C, OnePass):
        learner = cls(task.reward_function(), task.arena(True), features, config, 3)
        learner.learn(Budget(2, 256))
        weights.append(learner.params.data.copy())
    assert np.array_equal(*weights)


def test_final_weights_of_tail_average_and_extrapolation():
    """Tail averaging stores the mean of A2C's last half of iterates; extrapolation by 1 is A2C (to rounding); the
    best iterate is the weights that collected the best rollout."""
    import numpy as np

    from lifelong.agents.a2c import A2C
    from lifelong.agents.config import A2CConfig, Budget
    from lifelong.representation import FULL, features_for
    from lifelong.tasks import builtin_tasks

    study = _study("fine_tune_settings")

    class Recorded(A2C):
        def train(self, rollout):
            losses = super().train(rollout)
            self.iterates.append(self.params.data.copy())
            return losses

    class ByOne(study.Extrapolated):
        LAMBDA = 1.0

    task = builtin_tasks()["C3"]
    features, config = features_for(FULL, task.features), A2CConfig(robots=4, n_steps=8)

    def trained(cls):
        learner = cls(task.reward_function(), task.arena(True), features, config, 3)
        learner.iterates = []
        result = learner.learn(Budget(1, 256))
        return learner, result

    plain, _ = trained(Recorded)
    tail, result = trained(study.TailAverage)
    expected = np.mean(plain.iterates[4:], axis=0)  # 8 updates: the last 4
    assert np.array_equal(tail.params.data, expected) and not np.array_equal(expected, plain.params.data)
    assert np.array_equal(result.actor["0.weight"].numpy(), tail.actor.state_dict()["0.weight"].numpy())
    np.testing.assert_allclose(trained(ByOne)[0].params.data, plain.params.data, rtol=0, atol=1e-6)

    class RecordedRewards(Recorded):
        def train(self, rollout):
            self.scores.append((float(rollout.rewards.mean()), self.params.data.copy()))
            return super().train(rollout)

    recorded = RecordedRewards(task.reward_function(), task.arena(True), features, config, 3)
    recorded.iterates, recorded.scores = [], []
    recorded.learn(Budget(1, 256))  # the rewards and weights the best-iterate learners see, update by update
    for cls, first in ((study.BestIterate, 0), (study.BestIterateLastHalf, 4)):
        learner = cls(task.reward_function(), task.arena(True), features, config, 3)
        learner.learn(Budget(1, 256))
        assert np.array_equal(learner.params.data, max(recorded.scores[first:], key=lambda s: s[0])[1])


def test_fine_tune_settings_with_other_fine_tuning_seeds(tmp_path, monkeypatch, capsys):
    """Each offset fine-tunes the same start with other seeds, under its own tag; offset 0 keeps the old tag."""
    from lifelong import Library, experiments

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 2048, 2, 1, 50))
    monkeypatch.setattr(sys, "argv", ["fine_tune_settings.py", str(tmp_path / "t.db"), "--scale", "tiny",
                                      "--trials", "2", "--test-episodes", "1", "--settings", "default",
                                      "tail average", "--fine-tune-seeds", "0", "7"])
    _study("fine_tune_settings").main()
    out = capsys.readouterr().out
    assert "| m1, default @ 2% (seed +7) |" in out and "(4 fine-tunings a cell)" in out
    assert "| m1, tail average @ 1% | " in out.split("over the 2 fine-tuning seeds")[1]
    store = Library(str(tmp_path / "t.db")).store
    same, other = (store.starting_point(store.skill_id_by_tag(f"tiny/C3/ft-default-2%{t}/t0")) for t in ("", "-seed+7"))
    assert not same.weights[0]["2.weight"].equal(other.weights[0]["2.weight"])


def test_superset_start_study_runs(tmp_path, monkeypatch, capsys):
    """The C4 routes are fine-tuned on C3's task (stored as C3 skills, with C4's skill as their parent)."""
    from lifelong import Library, experiments

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 2048, 2, 1, 50))
    monkeypatch.setattr(sys, "argv", ["superset_start.py", str(tmp_path / "t.db"), "--scale", "tiny",
                                      "--trials", "2", "--test-episodes", "1", "--per-trial"])
    _study("superset_start").main()
    out = capsys.readouterr().out
    assert "C3's reward in Test_Arena_4" in out and "C3's reward in Test_Arena_3" in out
    assert "m1 + 1% on C4 + 1% on C3" in out
    lib = Library(str(tmp_path / "t.db"))
    routed = lib.skill_info(lib.skill_id_by_tag("tiny/C3/super-c4-1%-1%/t0"))
    via = lib.skill_info(lib.skill_id_by_tag("tiny/C4/ft-default-1%/t0"))
    assert routed.task == "C3" and via.task == "C4"
    assert [(q.task, q.role) for q in routed.parents] == [("C4", "fine-tuned-from")]


def test_the_burger_studies_run(monkeypatch):
    """studies/burger_budget.py and burger_peers.py at a tiny scale: a curve, a random baseline, a step count."""
    monkeypatch.syspath_prepend(str(STUDIES))  # burger_budget imports the check of burger_peers, beside it
    peers = _study("burger_peers")
    monkeypatch.setattr(peers, "STEPS", 20)
    budget = _study("burger_budget")
    row = budget.run(("b1", 0, 4096, 2048))
    assert len(row["curve"]) == 2 and row["steps"] == 4096 and "random" in row
    mine = peers.run(("ours", "B1", 0, 2048, 4096, -1e9))  # any check meets this target: one increment
    assert mine["reached_at"] == 2048 and len(mine["curve"]) == 1
    pytest.importorskip("stable_baselines3")
    theirs = peers.run(("sb3-ppo", "B1", 0, 2048, 2048, 1e9))  # none does: the cap
    assert theirs["reached_at"] is None and len(theirs["curve"]) == 1
    monkeypatch.setattr(peers, "TEST_TRIALS", 2)
    full = peers.run(("ours", "B1", 0, 2048, 4096, -1e9, False))  # --full-budget: on to the cap, then tested
    assert len(full["curve"]) == 2 and full["reached_at"] == 2048 and isinstance(full["test"], float)
    # a stream's own check (--stream-json): its shape, not the quick one, scores every increment
    shaped = peers.run(("ours", "B1", 0, 2048, 2048, 1e9, True, peers.Shape(2, 1, 15, 30_000)))
    assert len(shaped["curve"]) == 1 and shaped["curve"][0][1] != mine["curve"][0][1]
    drawn = peers.run(("ours", "B1", 0, 2048, 2048, 1e9, True, peers.Shape(2, 1, 15, 30_000, drawn=True)))
    assert drawn["curve"][0][1] != shaped["curve"][0][1]  # the same skill, checked drawing its actions
    b1 = peers.builtin_tasks("turtlebot3-burger")["B1"]
    turn = peers.check(lambda x: np.tile([0.0, 1.0], (len(x), 1)), b1, ["l00"], 2, 30_000)
    assert turn == peers.check(lambda x: np.tile([0.0, 1.0], (len(x), 1)), b1, ["l00"],
                               shape=peers.Shape(2, peers.EPISODES, 20, 30_000))


def test_the_burger_collapse_study_runs(monkeypatch):
    """studies/burger_collapse.py at a tiny scale: a row of log-std, mean-action statistics and a check."""
    monkeypatch.syspath_prepend(str(STUDIES))
    monkeypatch.setattr(_study("burger_peers"), "STEPS", 20)
    collapse = _study("burger_collapse")
    monkeypatch.setattr(collapse, "STEPS", 20)
    (row,) = collapse.run("b1", 0, [2048])
    assert row["steps"] == 2048 and len(row["log_std"]) == 2 and all(0 <= x <= 1 for x in row["outside"])
    assert isinstance(row["check"], float)


def test_kinds_readings_runs_on_a_finished_kinds_experiment(tmp_path, monkeypatch, capsys):
    import importlib.util

    from lifelong import Library, experiments

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 128, 1, 1, 30))
    experiments.kinds(Library(str(tmp_path / "k.db")), "tiny", "inline", compounds=["X-black", "C1"])
    spec = importlib.util.spec_from_file_location("kinds_readings", STUDIES / "kinds_readings.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    monkeypatch.setattr(sys, "argv", ["kinds_readings.py", str(tmp_path / "k.db"), "--scale", "tiny"])
    study.main()
    out = capsys.readouterr().out
    assert "| X-black | contradictory |" in out and "| C1 | disjoint |" in out and "never vary, mutual" in out


def test_the_realizations_table_reads_table3_results(tmp_path):
    """Two Table III realizations (their JSON as `experiment table3 --json` writes it, cut to the keys read)
    into the spread table docs/results.md shows."""
    import json

    paths = []
    for name, m1, poe in (("paper", 0.66, 0.46), ("paper-from10", 0.76, 0.80)):
        variants = {"m1": {"over_random_ratio": m1}, "poe": {"over_random_ratio": poe},
                    "m1 + fine-tune 10%": {"over_random_ratio": 1.0}}
        result = {"scale": {"name": name}, "rows": [{"task": "C1", "variants": variants,
                                                     "best_constituent_over_random_ratio": 0.6}]}
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(result))
    r = subprocess.run([sys.executable, str(STUDIES / "realizations.py"), *map(str, paths)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert "| compound | policy | paper | paper-from10 | mean | range |" in r.stdout
    assert "| C1 | m1 | 0.66 | 0.76 | 0.71 | 0.66–0.76 |" in r.stdout
    assert "| C1 | **best zero-shot** | m1 0.66 | poe 0.80 | | |" in r.stdout  # fine-tunings are not zero-shot


def test_ppo_head_speed_trains_both_paths_to_one_actor():
    study = _study("ppo_head_speed")
    (_, fused), (_, plain) = study.rate(2048, True), study.rate(2048, False)
    assert all(torch.equal(fused[k], plain[k]) for k in fused)


def test_the_burger_test_protocol_study_runs(tmp_path, monkeypatch):
    """studies/burger_test_protocol.py on two tiny stored B1 scratch skills: each tested by its mean and by
    draws from the same starts, beside the random policy."""
    from lifelong import Budget, Library, TrainRun

    protocol = _study("burger_test_protocol")
    monkeypatch.setattr(protocol, "WHO", {"scratch": protocol.WHO["scratch"]})
    lib = Library(str(tmp_path / "kb.db"))
    lib.add_builtin_tasks("turtlebot3-burger")
    lib.train_tagged([TrainRun(f"{protocol.SCALE}/B1/scratch/t{i}", "B1", seed=i) for i in range(2)],
                     Budget(1, 2048), executor="inline")
    rows = protocol.per_trial(lib, "B1", 2, 1, 60)
    assert set(rows) == {"mean", "drawn"} and rows["mean"]["random"] == rows["drawn"]["random"]
    assert rows["mean"]["scratch"] != rows["drawn"]["scratch"]
    text = protocol.table({"B1": rows})
    assert "| B1 | scratch | mean |" in text and "| B1 | scratch | drawn |" in text
