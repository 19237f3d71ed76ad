"""Bad input a newcomer hits: a clear error, exit code 2, and a database left byte-identical."""

import hashlib
import sqlite3
from pathlib import Path

import pytest
from lifelong.cli.main import app
from typer.testing import CliRunner

from lifelong import Library
from tests.helpers import invoke, snapshot

ROOT = Path(__file__).resolve().parents[2]




@pytest.mark.parametrize("content", [b"hello, I am a text file\n", b"SQLite format 3\x00" + b"garbage" * 300],
                         ids=["text", "fake-header"])
def test_a_file_that_is_not_a_database(tmp_path, content):
    db = tmp_path / "notes.db"
    db.write_bytes(content)
    before = snapshot(tmp_path)
    r = invoke(db, "report")
    assert r.exit_code == 2 and "not a lifelong knowledge base" in r.output and "Traceback" not in r.output
    assert snapshot(tmp_path) == before


def test_a_newer_schema_in_delete_journal_mode_is_refused_byte_identical(tmp_path):
    db = tmp_path / "kb.db"
    Library(str(db)).close()
    con = sqlite3.connect(db)
    con.execute("PRAGMA journal_mode=DELETE")
    con.execute("UPDATE alembic_version SET version_num = '9999'")
    con.commit()
    con.close()
    before = snapshot(tmp_path)
    r = invoke(db, "report")
    assert r.exit_code == 2 and "upgrade lifelong" in r.output
    assert snapshot(tmp_path) == before  # no -wal/-shm files, the header still says DELETE


def test_an_and_that_repeats_a_task_or_names_itself(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "report").exit_code == 0
    before = snapshot(tmp_path)  # a fresh library: looking up the paper's tasks stores nothing
    r = invoke(db, "add-task", "C9", "--and", "p1", "--and", "C1")
    assert r.exit_code == 2 and "which is task C1 already" in r.output
    r = invoke(db, "add-task", "X", "--and", "X", "--and", "p1")
    assert r.exit_code == 2 and "cannot be built on itself" in r.output
    task = tmp_path / "files" / "x.toml"
    task.parent.mkdir()
    task.write_text('name = "X"\nand = ["X", "p1"]\n')
    r = invoke(db, "add-task", "X", "--from-file", str(task))
    assert r.exit_code == 2 and "x.toml" in r.output and "itself" in r.output
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize(("args", "says"), [
    (["add-task", "X", "--and", "p1", "--or", "p3"], "give --and or --or, not both"),
    (["add-task", "X", "--or", "p1"], "an OR needs at least two distinct primitives"),
    (["add-task", "X", "--or", "p1", "--or", "p1"], "an OR cannot repeat a task"),
    (["add-task", "X", "--or", "X", "--or", "p1"], "cannot be built on itself: an OR"),
    (["add-task", "X", "--or", "C1", "--or", "p2"], "C1 is an AND, and an OR is built on primitives"),
    (["diagnose", "p1"], "p1' is a primitive; diagnose explains a compound"),
    (["compose", "C1", "--method", "or-max"], "does not compose an AND"),
], ids=["and-and-or", "single", "repeat", "itself", "or-of-and", "diagnose-primitive", "or-max-on-and"])
def test_bad_ors_are_one_line_exit_2_and_store_nothing(tmp_path, args, says):
    db = tmp_path / "kb.db"
    assert invoke(db, "add-task", "O9", "--or", "p1", "--or", "p3").exit_code == 0
    before = snapshot(tmp_path)
    r = invoke(db, *args)
    assert r.exit_code == 2 and says in r.output and len(r.output.strip().splitlines()) == 1, r.output
    assert snapshot(tmp_path) == before


def test_an_or_of_the_same_set_is_the_same_task_and_an_and_of_it_is_not(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "add-task", "O9", "--or", "p1", "--or", "p3").exit_code == 0
    r = invoke(db, "add-task", "O8", "--or", "p3", "--or", "p1")
    assert r.exit_code == 2 and "which is task O9 already" in r.output
    task = tmp_path / "both.toml"
    task.write_text('name = "Y"\nand = ["p1", "p2"]\nor = ["p1", "p2"]\n')
    r = invoke(db, "add-task", "Y", "--from-file", str(task))
    assert r.exit_code == 2 and "give 'and' or 'or', not both" in r.output
    task.write_text('name = "Y"\nor = ["p2", "p1"]\n')
    assert invoke(db, "add-task", "Y", "--from-file", str(task)).exit_code == 0


@pytest.mark.parametrize(("args", "says"), [
    (["add-task", "X", "--and", "p1", "--and", "p3", "--and-reward", "max"], "and_reward must be mean"),
    (["add-task", "X", "--or", "p1", "--or", "p2", "--and-reward", "min"], "--and-reward is an AND's"),
    (["add-task", "X", "--and", "p3", "--and", "p1", "--and-reward", "min"], "which is task M9 already"),
    (["add-task", "X", "--and", "M9", "--and", "p2"], "M9 is an AND by its constituents' min, and this one by"),
], ids=["unknown", "on-an-or", "same-set", "nested-mix"])
def test_bad_and_rewards_are_one_line_exit_2_and_store_nothing(tmp_path, args, says):
    db = tmp_path / "kb.db"
    assert invoke(db, "add-task", "M9", "--and", "p1", "--and", "p3", "--and-reward", "min").exit_code == 0
    before = snapshot(tmp_path)
    r = invoke(db, *args)
    assert r.exit_code == 2 and says in r.output and len(r.output.strip().splitlines()) == 1, r.output
    assert snapshot(tmp_path) == before


def test_an_and_by_the_min_is_another_task_than_the_and_by_the_mean(tmp_path):
    """C1 is p1 AND p3 by the mean; the same set by the min is a task of its own, from the CLI or a file."""
    from lifelong.tasks import builtin_tasks

    db = tmp_path / "kb.db"
    assert invoke(db, "add-task", "C1-min", "--and", "p1", "--and", "p3", "--and-reward", "min").exit_code == 0
    task = tmp_path / "m.toml"
    task.write_text('name = "C4-min"\nand = ["p1", "p2", "p3"]\nand_reward = "min"\n')
    assert invoke(db, "add-task", "C4-min", "--from-file", str(task)).exit_code == 0
    task.write_text('name = "Y"\nreward = "lifelong.rewards:avoid_black"\nfeatures = ["gL"]\n'
                    'arena = "Training_Arena_3"\nand_reward = "min"\n')
    r = invoke(db, "add-task", "Y", "--from-file", str(task))
    assert r.exit_code == 2 and "and_reward is an AND's" in r.output
    with Library(str(db)) as lib:
        assert lib.task("C1-min").and_reward == "min" and lib.task("C4-min").and_reward == "min"
        assert lib.task("C1").and_reward == "mean"
    assert "and_reward" not in builtin_tasks()["C1"].model_dump(mode="json")  # stored tasks keep their bytes


@pytest.mark.parametrize("name", ["Ç9", "a b", "", "9lives", "x" * 65, "p1\n"])
def test_a_bad_task_name_is_one_line_that_says_the_rule(tmp_path, name):
    """Not pydantic's three lines and a link to its docs."""
    db = tmp_path / "kb.db"
    assert invoke(db, "report").exit_code == 0
    before = snapshot(tmp_path)
    r = invoke(db, "add-task", name, "--and", "p1", "--and", "p2")
    assert r.exit_code == 2 and len(r.output.strip().splitlines()) == 1, r.output
    assert "a task name starts with a letter and holds only letters, digits" in r.output
    assert "pydantic" not in r.output
    assert snapshot(tmp_path) == before


def test_task_file_errors_name_the_file_and_every_problem(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "report").exit_code == 0
    task = tmp_path / "files" / "p7.toml"
    task.parent.mkdir()
    task.write_text('name = "p7"\nreward = "nope:x"\nfeatures = ["zz"]\narena = "Nowhere"\n')
    before = snapshot(tmp_path)
    r = invoke(db, "add-task", "p7", "--from-file", str(task))
    text = " ".join(r.output.split())
    assert r.exit_code == 2 and str(task) in text
    assert "'nope:x' is not registered" in text and "unknown feature(s) zz" in text
    assert "unknown arena 'Nowhere'" in text
    task.write_text('name = 3\nfeatures = "x"\nbogus = 1\n')
    text = " ".join(invoke(db, "add-task", "p7", "--from-file", str(task)).output.split())
    assert "name:" in text and "features:" in text and "bogus:" in text
    assert snapshot(tmp_path) == before


def test_a_binary_or_unreadable_file_where_a_toml_file_goes(tmp_path):
    """Arena, task and stream files that are not text, or are folders: refused with the file named, exit 2."""
    db = tmp_path / "kb.db"
    assert invoke(db, "report").exit_code == 0
    files = tmp_path / "files"
    files.mkdir()
    (files / "blob.toml").write_bytes(b"\xff\xfe\x00\x00 not text")
    (files / "folder.toml").mkdir()
    before = snapshot(tmp_path)
    for name in ("blob.toml", "folder.toml"):
        path = str(files / name)
        for args in (["evaluate", "p1", "--random", "--arena", path],
                     ["add-task", "p7", "--reward", "lifelong.rewards:avoid_black", "--features", "gL",
                      "--arena", path],
                     ["add-task", "p7", "--from-file", path],
                     ["experiment", "stream", "--stream", path, "--scale", "quick"]):
            r = invoke(db, *args)
            text = " ".join(r.output.split())
            assert r.exit_code == 2 and path in text and "Traceback" not in text, (args, r.output)
            if name == "blob.toml":
                assert "not UTF-8 text" in text, (args, text)
    assert snapshot(tmp_path) == before


def test_an_arena_too_large_to_sample_is_refused(tmp_path):
    """A 1e9 m arena would need a start grid of 10^21 cells: refused by its size, not by a MemoryError."""
    arena = tmp_path / "files" / "huge.toml"
    arena.parent.mkdir()
    arena.write_text('name = "Huge"\nsize = [1e9, 2.0]\n')
    r = invoke(tmp_path / "kb.db", "evaluate", "p1", "--random", "--arena", str(arena))
    assert r.exit_code == 2 and "size.0: Input should be less than or equal to 20" in " ".join(r.output.split())


@pytest.mark.parametrize("args,needle", [
    (["train", "p1", "--seed", "-1"], "Invalid value for '--seed'"),
    (["evaluate", "p1", "--random", "--seed", "-5"], "Invalid value for '--seed'"),
    (["compose", "C1", "--fine-tune", "1", "--seed", "-2"], "Invalid value for '--seed'"),
    (["train", "p1", "--trials", "2", "--workers", "0"], "Invalid value for '--workers'"),
    (["experiment", "table3", "--scale", "quick", "--workers", "-1"], "Invalid value for '--workers'"),
    (["train", "p1", "--representation", "7"], "representation must be 1 (shared state vector) or 2"),
    (["compose", "C1", "--weights", "1e308", "--weights", "1e308"], "weights that are not finite (they overflow)"),
    (["compose", "C1", "--fine-tune", "0"], "Invalid value for '--fine-tune'"),
    (["compose", "C1", "--fine-tune-robots", "4"], "give --fine-tune EPISODES too"),
    (["compose", "C1", "--fine-tune", "1", "--fine-tune-lr", "nan"], "learning rate must be a finite number > 0"),
    (["compose", "C1", "--fine-tune", "1", "--fine-tune-robots", "0"], "Invalid value for '--fine-tune-robots'"),
    (["experiment", "table3", "--scale", "quick", "--fine-tune-robots", "4"], "No such option: --fine-tune-robots"),
    (["experiment", "finetune", "--scale", "quick", "--fine-tune-lr", "nan"], "must be a finite number > 0"),
    (["experiment", "table3", "--scale", "quick", "--trials", "1"], "--trials must be at least 2"),
])
def test_arguments_out_of_range(tmp_path, args, needle):
    """Refused with nothing stored: seeds, workers and representations failed in a worker (exit 1, after
    compose --fine-tune had stored its composed skill), and huge coefficients stored infinite weights."""
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "200").exit_code == 0
    assert invoke(db, "train", "p3", "--episodes", "1", "--steps", "200").exit_code == 0
    before = snapshot(tmp_path)
    r = invoke(db, *args)
    assert r.exit_code == 2 and needle in " ".join(r.output.split()), r.output
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("args,needle", [
    (["plot", "curves", "1", "--out", "{out}"], "{out} is a folder: give the figure's file name, e.g. "
                                                "{out}/figure.png"),
    (["plot", "curves", "1", "--out", "{file}/x.png"], "cannot write {file}/x.png: {file} is a file, not a folder"),
    (["plot", "curves", "1", "--out", "{out}/x.pdf"], "the figure is written as PNG; give a file name ending in .png"),
    (["plot", "trajectory", "1", "--out", "{out}/x.jpg"], "give a file name ending in .png"),
    (["diagnose", "C1", "--steps", "100", "--figure", "{file}/d.png"], "{file} is a file, not a folder"),
    (["experiment", "table3", "--scale", "quick", "--figures", "{file}"],
     "{file} is a file: give a folder for the figures"),
    (["experiment", "table3", "--scale", "quick", "--markdown", "{out}"],
     "{out} is a folder: give the table's file name"),
    (["demo", "--out-dir", "{file}/demo"], "cannot make the folder {file}/demo: {file} is a file"),
    (["train", "p1", "--episodes", "1", "--steps", "100", "--log-dir", "{file}"],
     "{file} is a file: give a folder for the training logs"),
])
def test_a_path_that_cannot_be_written_is_refused_before_any_work(tmp_path, args, needle):
    """Figures and tables: a folder where a file goes, a file where a folder goes, or another format than the
    PNG a figure is; refused up front (an experiment used to run for minutes, then fail writing), nothing made."""
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "200").exit_code == 0
    assert invoke(db, "train", "p3", "--episodes", "1", "--steps", "200").exit_code == 0
    assert invoke(db, "compose", "C1").exit_code == 0
    (tmp_path / "out").mkdir()
    (tmp_path / "a-file").write_text("")
    before = snapshot(tmp_path)
    paths = {"out": tmp_path / "out", "file": tmp_path / "a-file"}
    r = invoke(db, *(a.format(**paths) for a in args))
    assert r.exit_code == 2 and needle.format(**paths) in " ".join(r.output.split()), r.output
    assert snapshot(tmp_path) == before and not any((tmp_path / "out").iterdir())


def test_warnings_are_one_line_each(tmp_path):
    """A warning reads ``warning: ...``: not Python's file name, line number and source line. Coefficients that
    do not sum to 1 still compose (Σ c_i θ_i is documented), with a warning saying what they make."""
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "200").exit_code == 0
    assert invoke(db, "train", "p3", "--episodes", "1", "--steps", "200", "--seed", "1").exit_code == 0
    r = invoke(db, "compose", "C1", "--weights", "1", "--weights", "1")
    assert r.exit_code == 0, r.output
    lines = [line for line in r.output.splitlines() if line.startswith("warning: ")]
    assert len(lines) == 2 and "do not share an initialization" in lines[0], r.output
    assert "the coefficients sum to 2, so the composed parameters, Σ c_i θ_i, are 2 × a weighted average" in lines[1]
    assert "UserWarning" not in r.output and ".py:" not in r.output
    r = invoke(db, "compose", "C1", "--weights", "0.25", "--weights", "0.75")
    assert r.exit_code == 0 and "sum to" not in r.output, r.output


def test_a_database_password_is_never_printed(tmp_path):
    """A URL's password stays out of messages (they end up in logs): no server listens on port 1."""
    url = "postgresql+psycopg://lab:s3cret@127.0.0.1:1/skills"
    for args in (["report"], ["experiment", "table3", "--scale", "quick"]):
        r = CliRunner().invoke(app, ["--db", url, *args])
        assert r.exit_code == 2 and "cannot open the knowledge base" in r.output, r.output
        assert "s3cret" not in r.output and "lab:***@127.0.0.1:1" in r.output


def test_a_skill_stored_without_a_critic_is_still_evaluated(tmp_path):
    db = tmp_path / "kb.db"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "64", "--executor", "inline").exit_code == 0
    assert invoke(db, "train", "p3", "--episodes", "1", "--steps", "64", "--executor", "inline").exit_code == 0
    con = sqlite3.connect(db)
    con.execute("UPDATE skills SET critic_weights = ?, critic_sha256 = ?", (b"", hashlib.sha256(b"").hexdigest()))
    con.commit()
    con.close()
    r = invoke(db, "evaluate", "1", "--trials", "1", "--episodes", "1", "--steps", "20", "--json")
    assert r.exit_code == 0, r.output
    r = invoke(db, "compose", "C1")
    assert r.exit_code == 2 and "no stored critic" in r.output


def test_help_shows_no_value_for_flags_and_describes_every_option():
    runner = CliRunner()
    commands = [[c.name or c.callback.__name__.replace("_", "-")] for c in app.registered_commands]
    commands += [[g.name, c.name] for g in app.registered_groups for c in g.typer_instance.registered_commands]
    for command in commands:
        r = runner.invoke(app, [*command, "--help"], terminal_width=200)
        assert r.exit_code == 0 and "<bool>" not in r.output, command
    from typer.main import get_command

    group = get_command(app)
    undocumented = [(name, p.name) for name, cmd in group.commands.items() for p in getattr(cmd, "params", [])
                    if not getattr(p, "help", None) and p.param_type_name == "option"]
    assert not undocumented, undocumented
