"""`lifelong solve` and `lifelong experiment stream` from the command line: refusals are exit 2 with the
database byte-identical; a target the cap cannot reach is exit 1 with the verdict."""

import json

import pytest

from lifelong import Budget, Library
from tests.helpers import invoke, snapshot

CHECK = ["--check-trials", "2", "--check-episodes", "1", "--check-steps", "300"]


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "kb" / "kb.db"
    path.parent.mkdir()
    lib = Library(str(path))
    lib.train_many(["p1", "p3"], Budget(2, 1_000), executor="inline")
    lib.close()
    return path


@pytest.mark.parametrize("args, message", [
    (["C1", "--target-reward", "1", "--cap", "0"], "must be positive"),
    (["C1", "--target-reward", "1", "--increment", "9000", "--cap", "5000"], "larger than the cap"),
    (["C1", "--target", "0.9", "--target-reward", "1"], "not both or neither"),
    (["C1"], "not both or neither"),
    (["C1", "--target", "-1"], "positive normalized score"),
    (["C1", "--target", "0.95"], "learned from scratch as its reference"),
    (["C9", "--target-reward", "1"], "no task named 'C9'"),
    (["C1", "--target-reward", "1", "--check-trials", "0"], "at least 1"),
    (["C1", "--target-reward", "nan"], "finite"),
])
def test_solve_refuses_bad_input_byte_identical(db, args, message):
    before = snapshot(db.parent)
    r = invoke(db, "solve", *args)
    assert r.exit_code == 2, r.output
    assert message in " ".join(r.output.split()) and "Traceback" not in r.output
    assert snapshot(db.parent) == before


def test_solve_stops_at_its_cap_and_says_so_then_reuses(db):
    r = invoke(db, "solve", "C1", "--target-reward", "1e9", "--cap", "2000", "--increment", "1000", *CHECK)
    assert r.exit_code == 1 and "stopped at the cap of 2,000 steps" in r.output and "Traceback" not in r.output
    r = invoke(db, "solve", "C1", "--target-reward", "-1e9", "--json", *CHECK)
    assert r.exit_code == 0
    solution = json.loads(r.stdout)
    assert solution["met"] and solution["steps"] == 0 and solution["history"][0]["action"] == "reuse"
    skill = solution["history"][0]["skill"]
    shown = json.loads(invoke(db, "show", str(skill), "--json").stdout)["evaluations"]
    assert shown and {e["purpose"] for e in shown} == {"check"}  # solve's checks are not tests, and say so


@pytest.mark.parametrize("text, message", [
    ('tasks = ["C1", "p1", "p3"]', "C1 arrives before its constituent p1, p3"),
    ('tasks = ["p1", "nope"]', "unknown task 'nope'"),
    ('name = "no tasks"', "lists its tasks (tasks = [...]) or draws them ([draw])"),
    ("name = 3", "name: Input should be a valid string"),
])
def test_experiment_stream_refuses_a_bad_stream_byte_identical(db, text, message):
    stream = db.parent.parent / "s.toml"
    stream.write_text(text)
    before = snapshot(db.parent)
    r = invoke(db, "experiment", "stream", "--stream", str(stream))
    assert r.exit_code == 2 and message in " ".join(r.output.split()) and "Traceback" not in r.output
    assert snapshot(db.parent) == before


def test_experiment_stream_names_built_in_files_and_no_other_experiment_takes_one(db, tmp_path):
    before = snapshot(db.parent)
    r = invoke(db, "experiment", "stream", "--stream", "nope")
    assert r.exit_code == 2 and "no stream file 'nope'" in r.output and "paper" in r.output
    r = invoke(db, "experiment", "table3", "--stream", str(tmp_path / "s.toml"))
    assert r.exit_code == 2 and "No such option: --stream" in r.output  # each experiment has its own options
    r = invoke(db, "experiment", "stream", "--stream", str(tmp_path / "missing.toml"))
    assert r.exit_code == 2 and "no such stream file" in r.output
    # --robot e-puck said outright is not the default: a Burger stream file is refused, not run on the Burger
    r = invoke(db, "experiment", "stream", "--stream", "burger", "--robot", "e-puck")
    assert r.exit_code == 2 and "not the e-puck that --robot names" in r.output
    r = invoke(db, "experiment", "limit", "--limit-file", "b1-b6", "--robot", "e-puck")
    assert r.exit_code == 2 and "not the e-puck that --robot names" in r.output
    r = invoke(db, "experiment", "table3", "--increment", "5000")
    assert r.exit_code == 2 and "No such option: --increment" in r.output
    for table in ("stream", "limit"):
        r = invoke(db, "experiment", table, "--increment", "0")
        assert r.exit_code == 2 and "--increment must be between 1 and the scale's budget (100,000" in r.output
    assert snapshot(db.parent) == before
