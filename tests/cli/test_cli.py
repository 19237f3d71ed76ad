import json
import re
import subprocess
import sys
from functools import partial
from pathlib import Path

import pytest
from lifelong.cli.main import app
from typer.testing import CliRunner

from tests.helpers import invoke, tiny_scale

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def run(tmp_path):
    return partial(invoke, tmp_path / "kb.db")


def test_primitive_to_report_end_to_end(run):
    assert run("add-task", "p1", "--reward", "lifelong.rewards:avoid_obstacles", "--features", "pFR",
               "--features", "pFL", "--arena", "Training_Arena_1").exit_code == 0
    assert run("add-task", "p3", "--reward", "lifelong.rewards:avoid_black", "--features", "gL",
               "--arena", "Training_Arena_3").exit_code == 0
    assert run("add-task", "C1", "--and", "p1", "--and", "p3", "--arena", "Test_Arena_1").exit_code == 0
    r = run("compose", "C1", "--train-missing", "--episodes", "1", "--steps", "256")
    assert r.exit_code == 0, r.output
    assert "distilled" not in r.output  # method 1 averages, nothing to keep
    r = run("compose", "C1", "--method", "arbitration")
    assert r.exit_code == 0 and "keeps the most likely action in" in r.output, r.output
    skill = json.loads(r.stdout.splitlines()[-1])["skill"]
    assert 0 < json.loads(run("show", str(skill), "--json").stdout)["fidelity"] <= 1
    r = run("evaluate", "C1", "--trials", "2", "--episodes", "1", "--steps", "50", "--json")
    data = json.loads(r.stdout)
    assert {"task", "skill", "arena", "trials", "episodes", "mean_reward_per_episode", "std_reward_per_episode",
            "per_trial"} <= data.keys() and data["arena"] == "Test_Arena_4"
    r = run("report", "--json")
    tasks = json.loads(r.stdout)
    assert [t["name"] for t in tasks if not t["builtin"]] == ["p1", "p3", "C1"]
    assert {t["name"] for t in tasks if t["builtin"]} >= {"p2", "C2", "C4", "b1", "B7"}  # listed, not stored
    assert run("report").exit_code == 0
    assert [t["name"] for t in json.loads(run("report", "--task", "C1", "--json").stdout)] == ["C1"]
    assert run("report", "--task", "C9").exit_code == 2


def test_the_papers_tasks_need_no_registration(run):
    r = run("train", "p2", "--episodes", "1", "--steps", "64", "--executor", "inline")
    assert r.exit_code == 0, r.output
    names = [t["name"] for t in json.loads(run("report", "--json").stdout) if not t["builtin"]]
    assert names == ["p1", "p2", "p3", "C1", "C2", "C3", "C4"]


@pytest.mark.parametrize("args,needle", [
    (("add-task", "px", "--reward", "os:system", "--features", "c", "--arena", "Training_Arena_2"), "not registered"),
    (("add-task", "px", "--reward", "lifelong.rewards:follow_blue", "--features", "zz", "--arena",
      "Training_Arena_2"), "unknown feature"),
    (("add-task", "px", "--reward", "lifelong.rewards:follow_blue", "--features", "c", "--arena", "Nowhere"),
     "unknown arena"),
    (("add-task", "C9", "--and", "nope", "--and", "p1"), "no task named"),
    (("train", "p9"), "no task named"),
    (("train", "p1", "--episodes", "0"), "budget"),
    (("train", "p1", "--n-steps", "0"), "n_steps must be a whole number >= 1"),
    (("train", "p1", "--gamma", "1.5"), "gamma"),
    (("train", "p1", "--weight-init", "xavier"), "weight_init must be one of torch, orthogonal, got 'xavier'"),
    (("train", "p1", "--grad-clip", "both"), "grad_clip must be one of per-network, joint, got 'both'"),
    (("experiment", "table2", "--gamma", "1.5"), "gamma"),
    (("compose", "C1", "--method", "1"), "no trained skill"),
    (("evaluate", "p1", "--trials", "0"), "trials"),
])
def test_bad_input_exits_2_with_a_message(run, args, needle):
    r = run(*args)
    assert r.exit_code == 2, r.output
    assert needle in r.output


def test_train_with_sb3s_init_and_clipping_is_stored_with_the_skill(run, tmp_path):
    """``--weight-init orthogonal --grad-clip joint`` trains as Stable-Baselines3 does and the skill says so; the
    initial networks it stored are that initialization (zero biases), for task arithmetic."""
    from lifelong import Library

    r = run("train", "b1", "--episodes", "1", "--steps", "256", "--weight-init", "orthogonal", "--grad-clip",
            "joint", "--executor", "inline")
    assert r.exit_code == 0, r.output
    lib = Library(str(tmp_path / "kb.db"))
    stored = lib.store.trained_with(1)[0]
    assert stored["weight_init"] == "orthogonal" and stored["grad_clip"] == "joint"
    actor, _ = lib.store.constituents([1]).parts[0].init
    assert not actor["0.bias"].any() and actor["4.weight"].abs().max() < 0.05


def test_compose_without_trained_constituents_is_refused(run):
    run("add-task", "p1", "--reward", "lifelong.rewards:avoid_obstacles", "--features", "pFR", "--arena",
        "Training_Arena_1")
    run("add-task", "p2", "--reward", "lifelong.rewards:follow_blue", "--features", "c", "--arena",
        "Training_Arena_2")
    run("add-task", "C3", "--and", "p1", "--and", "p2")
    r = run("compose", "C3")
    assert r.exit_code == 2 and "--train-missing" in r.output
    assert "is a primitive" in run("compose", "p1").output


def test_every_command_is_documented():
    doc = (ROOT / "docs" / "cli.md").read_text()
    names = {c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands}
    names |= {f"{g.name} {c.name}" for g in app.registered_groups for c in g.typer_instance.registered_commands}
    missing = [n for n in sorted(names) if not re.search(rf"`lifelong {n}\b", doc)]
    assert not missing, f"docs/cli.md lacks {missing}"


def test_the_command_reference_in_docs_cli_md_is_the_commands_help():
    from lifelong.cli.reference import rewritten

    doc = (ROOT / "docs" / "cli.md").read_text()
    assert rewritten(doc, app) == doc, "docs/cli.md drifted from --help: python -m lifelong.cli.reference docs/cli.md"


def test_the_top_level_help_names_every_experiment():
    r = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "200"})
    assert all(name in r.output for name in ("table2", "table3", "finetune", "stream", "limit")), r.output


def test_installed_entry_point(tmp_path):
    exe = Path(sys.executable).with_name("lifelong")
    r = subprocess.run([str(exe), "--db", str(tmp_path / "e.db"), "report", "--json"], capture_output=True,
                       text=True)
    tasks = json.loads(r.stdout)  # a fresh library: nothing stored, the built-in tasks listed as such
    assert r.returncode == 0 and tasks and all(t["builtin"] and not t["skills"] for t in tasks)
    assert {"p1", "C4", "b1", "B7"} <= {t["name"] for t in tasks}


def test_show_and_plot(run, tmp_path):
    run("add-task", "p1", "--reward", "lifelong.rewards:avoid_obstacles", "--features", "pFR", "--arena",
        "Training_Arena_1")
    r = run("train", "p1", "--episodes", "2", "--steps", "256", "--trials", "2", "--executor", "inline")
    assert r.exit_code == 0, r.output
    assert json.loads(run("show", "p1", "--json").stdout)["skills"][0]["origin"] == "trained"
    info = json.loads(run("show", "1", "--json").stdout)
    assert info["task"] == "p1" and len(info["run"]["episode_rewards"]) == 2
    assert run("show", "1").exit_code == 0
    assert run("plot", "curves", "1", "2", "--out", str(tmp_path / "c.png")).exit_code == 0
    r = run("plot", "trajectory", "1", "--steps", "50", "--out", str(tmp_path / "t.png"))
    assert r.exit_code == 0 and (tmp_path / "t.png").stat().st_size > 0
    assert run("show", "99").exit_code == 2


def test_demo_end_to_end_at_a_tiny_scale(run, tmp_path, monkeypatch):
    from lifelong.tools import demo

    monkeypatch.setitem(demo.DEMO_SCALES, "tiny", tiny_scale(1, 256, 2, 1, 50))
    r = run("demo", "--scale", "tiny", "--out-dir", str(tmp_path))
    assert r.exit_code == 0, r.output
    assert "C4" in r.stdout and "constituent" in r.stdout and "Steps: learning the 4 compounds" in r.stdout
    assert (tmp_path / "C4_composed.png").exists()
    skills = len(json.loads(run("report", "--json").stdout)[3]["skills"])  # C1: scratch, composed, fine-tuned
    assert run("demo", "--scale", "tiny", "--out-dir", str(tmp_path)).exit_code == 0  # reuses, composes nothing new
    assert len(json.loads(run("report", "--json").stdout)[3]["skills"]) == skills
    assert run("demo", "--scale", "huge").exit_code == 2


def test_add_task_from_file_and_train_in_another_arena(run, tmp_path):
    (tmp_path / "p1.toml").write_text('name = "p1"\nreward = "lifelong.rewards:avoid_obstacles"\n'
                                      'features = ["pFR", "pFL"]\narena = "Training_Arena_1"\n')
    (tmp_path / "c.toml").write_text('name = "Cx"\nand = ["p1", "p3"]\narena = "Test_Arena_1"\n')
    (tmp_path / "bad.toml").write_text('name = "p9"\nrewards = "x:y"\n')
    assert run("add-task", "p1", "--from-file", str(tmp_path / "p1.toml")).exit_code == 0
    run("add-task", "p3", "--reward", "lifelong.rewards:avoid_black", "--features", "gL", "--arena",
        "Training_Arena_3")
    assert run("add-task", "Cx", "--from-file", str(tmp_path / "c.toml")).exit_code == 0
    r = run("add-task", "p9", "--from-file", str(tmp_path / "bad.toml"))
    assert r.exit_code == 2 and "bad.toml" in r.output and "rewards" in r.output
    r = run("train", "p1", "--arena", "Test_Arena_3", "--episodes", "1", "--steps", "128", "--executor", "inline")
    assert r.exit_code == 0, r.output
    assert json.loads(run("show", "1", "--json").stdout)["arena"] == "Test_Arena_3"


@pytest.mark.parametrize("db", ["/nonexistent-dir/x/kb.db", "nosuchdialect://x"])
def test_unusable_database_is_a_clear_error(db):
    r = CliRunner().invoke(app, ["--db", db, "report"])
    assert r.exit_code == 2 and "cannot open the knowledge base" in r.output


@pytest.mark.parametrize("robot", [[], ["--robot", "turtlebot3-burger"]])
def test_bench_eval_json(run, robot):
    r = run("bench", "eval", "--groups", "2", "--trials", "2", "--steps", "20", "--json", *robot)
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["groups"] == 2 and data["separate_s"] > 0 and data["together_s"] > 0 and data["speedup"] > 0
    assert data["arena"] == ("Burger_Test_Arena" if robot else "Test_Arena_4") and data["robot_steps_per_s"] > 0


def test_a_skill_is_named_by_its_run_tag(run, tmp_path):
    from lifelong import Budget, Library, TrainRun

    ids = Library(str(tmp_path / "kb.db")).train_tagged([TrainRun("quick/p1/scaffolded/rep1/t0", "p1")],
                                                        Budget(1, 128), "inline")
    skill = ids["quick/p1/scaffolded/rep1/t0"]
    by_tag = json.loads(run("show", "quick/p1/scaffolded/rep1/t0", "--json").stdout)
    assert by_tag["id"] == skill and by_tag["tag"] == "quick/p1/scaffolded/rep1/t0"
    scores = [json.loads(run("evaluate", target, "--trials", "1", "--episodes", "1", "--steps", "50", "--seed",
                             "7", "--json").stdout)["per_trial"] for target in (str(skill), by_tag["tag"])]
    assert scores[0] == scores[1]
    r = run("plot", "trajectory", by_tag["tag"], "--steps", "20", "--out", str(tmp_path / "t.png"))
    assert r.exit_code == 0, r.output
    r = run("evaluate", "quick/p1/scaffolded/rep1/t9")
    assert r.exit_code == 2 and "no skill has the run tag" in r.output
    assert run("evaluate", by_tag["tag"], "--random").exit_code == 2
    assert run("plot", "trajectory", "p1").exit_code == 2


def test_train_writes_logs_per_run(run, tmp_path):
    r = run("train", "p3", "--episodes", "2", "--steps", "64", "--trials", "2", "--log-dir", str(tmp_path / "logs"))
    assert r.exit_code == 0, r.output
    runs = sorted(p.name for p in (tmp_path / "logs").iterdir())
    assert runs == ["p3-rep1-scaffold-seed0-2x64-n8-g0.9", "p3-rep1-scaffold-seed1-2x64-n8-g0.9"]
    episodes = (tmp_path / "logs" / runs[0] / "episodes.csv").read_text().splitlines()
    assert episodes[0] == "episode,steps,reward,steps_per_s" and len(episodes) == 3


def test_compose_help_lists_the_operator_registry(run):
    from lifelong.composition import OPERATORS

    r = run("compose", "--help")
    assert r.exit_code == 0
    text = " ".join(r.output.split())
    assert all(f"{op.name}:" in text for op in OPERATORS.values())


def test_table3_printed_to_a_pipe_keeps_every_cell_whole(run, tmp_path, monkeypatch):
    """What the CLI prints of a Table III result (the experiment itself is tested in test_experiments.py: here a
    result of its shape, every operator's row in it, so the test renders in a second)."""
    from lifelong import experiments
    from lifelong.composition import operators_for

    def cell(mean: float) -> dict:
        return {"mean": mean, "std": 1.0, "points": [mean, mean], "band": [1.0, 1.0], "per_trial": [mean, mean],
                "mwu": {"u": 1.0, "p_value": 0.5, "reject_h0": False, "effect_a": 0.5}, "ratio": 0.9,
                "over_random_ratio": 0.8}

    labels = [op.label for op in operators_for("and")] + ["m1 + fine-tune 10%", "m1 + fine-tune 20%"]
    rows = [{"task": c, "constituents": ["p1", "p3"], "scratch_training": cell(1.0), "scratch": cell(100.0),
             "random": cell(-50.0), "alone": {"p1 alone": cell(20.0)}, "variants": {k: cell(80.0) for k in labels},
             "refused": {}, "best_constituent_over_random_ratio": 0.5} for c in ("C1", "C2", "C3", "C4")]
    result = {"experiment": "table3", "scale": vars(tiny_scale(1, 128, 2, 1, 20)) | {"robot": "e-puck"},
              "robot": "e-puck", "rows": rows, "wall_time_s": 1.0}
    monkeypatch.setattr(experiments, "table3", lambda *args, **kwargs: result)
    r = run("experiment", "table3", "--scale", "quick", "--figures", str(tmp_path))
    assert r.exit_code == 0, r.output
    assert "task-arithmetic" in r.stdout and "…" not in r.stdout and "normalized" in r.stdout


def test_add_task_train_compose_evaluate_report_on_both_back_ends(database_url):
    """The CLI end to end on SQLite and on a PostgreSQL server (tests/conftest.py)."""
    runner = CliRunner()

    def run(*args):
        r = runner.invoke(app, ["--db", database_url, *args])
        assert r.exit_code == 0, r.output
        return r

    run("add-task", "p1x", "--reward", "lifelong.rewards:avoid_obstacles", "--features", "pFR", "--arena",
        "Training_Arena_1")
    run("train", "p1x", "--episodes", "1", "--steps", "64", "--trials", "2", "--executor", "inline")
    run("compose", "C1", "--train-missing", "--episodes", "1", "--steps", "64")
    data = json.loads(run("evaluate", "C1", "--trials", "2", "--episodes", "1", "--steps", "20", "--json").stdout)
    assert data["arena"] == "Test_Arena_4" and len(data["per_trial"]) == 2
    tasks = {t["name"]: t for t in json.loads(run("report", "--json").stdout)}
    assert len(tasks["p1x"]["skills"]) == 2 and tasks["C1"]["skills"][0]["origin"] == "composed"
    assert tasks["C1"]["skills"][0]["last_evaluation"]["trials"] == 2


def test_add_task_takes_a_test_arena_and_compose_says_what_it_trained(run):
    r = run("add-task", "p3x", "--reward", "lifelong.rewards:avoid_black", "--features", "gL", "--arena",
            "Training_Arena_3", "--test-arena", "Test_Arena_1")
    assert r.exit_code == 0, r.output
    assert json.loads(run("show", "p3x", "--json").stdout)["test_arena"] == "Test_Arena_1"
    r = run("compose", "C1", "--train-missing", "--episodes", "1", "--steps", "256")
    assert r.exit_code == 0 and "trained the missing constituents first: p1, p3" in r.output, r.output
    r = run("compose", "C1", "--train-missing", "--episodes", "1", "--steps", "256")
    assert r.exit_code == 0 and "trained the missing" not in r.output  # a second call trains nothing


def test_a_bundle_whose_deflate_stream_is_corrupt_is_bad_input(run, tmp_path):
    import zipfile

    bundle = tmp_path / "broken.zip"
    with zipfile.ZipFile(bundle, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("manifest.json", json.dumps({"format": 1, "parts": {}}) + " " * 4000)
    data = bytearray(bundle.read_bytes())
    start = 30 + len("manifest.json")  # the local header, then the compressed data
    data[start:start + 8] = b"\xff" * 8
    bundle.write_bytes(bytes(data))
    r = run("import", str(bundle))
    assert r.exit_code == 2 and "not a readable bundle" in r.output and "Traceback" not in r.output, r.output


def test_compose_takes_the_constituent_skills_named_and_evaluate_scores_one_on_a_compound(run, tmp_path):
    from lifelong import Budget, Library, TrainRun

    lib = Library(str(tmp_path / "kb.db"))
    ids = lib.train_tagged([TrainRun("t/p1a", "p1"), TrainRun("t/p1b", "p1", seed=1), TrainRun("t/p3", "p3")],
                           Budget(1, 64), "inline")
    lib.close()
    r = run("compose", "C1", "--skill", "p1=t/p1a")  # not the newest p1
    assert r.exit_code == 0, r.output
    assert f"from p1 skill {ids['t/p1a']}, p3 skill {ids['t/p3']}" in r.output
    parents = json.loads(run("show", str(json.loads(r.stdout.splitlines()[-1])["skill"]), "--json").stdout)["parents"]
    assert [p["skill"] for p in parents] == [ids["t/p1a"], ids["t/p3"]]
    for bad, says in ((["--skill", "p2=1"], "p2 is not a constituent of C1"),
                      (["--skill", f"p1={ids['t/p3']}"], "is a skill of p3, not of p1"),
                      (["--skill", "p1"], "--skill takes CONSTITUENT=SKILL")):
        r = run("compose", "C1", *bad)
        assert r.exit_code == 2 and says in r.output, r.output
    r = run("evaluate", "t/p1a", "--on", "C1", "--trials", "2", "--episodes", "1", "--steps", "30", "--json")
    data = json.loads(r.stdout)
    assert data["task"] == "C1" and data["skill"] == ids["t/p1a"] and data["arena"] == "Test_Arena_4"
    evaluations = json.loads(run("show", "t/p1a", "--json").stdout)["evaluations"]
    assert evaluations[-1]["task"] == "C1" and evaluations[-1]["seeds"] == [10_000, 10_001]
    assert evaluations[-1]["purpose"] == "test"
    assert run("evaluate", "C1", "--random", "--on", "C1").exit_code == 2
