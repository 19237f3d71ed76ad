"""Property-based fuzzing of what users type: malformed arena files, task files and argument lists.

Every example must end in exit 0, or in a clear refusal (exit 2; 1 for a runtime failure) with no traceback,
and a refusal must leave the knowledge base byte-identical. Each test draws FUZZ_EXAMPLES examples (500 by
default, about 25 s a test; new ones on every run, except under CI=true, where Hypothesis derandomizes):
``FUZZ_EXAMPLES=5000`` for a longer search. The count tried is printed at the end of the session.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import math
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lifelong.cli.main import app
from typer.testing import CliRunner

from lifelong import Budget, Library, TrainRun

pytestmark = pytest.mark.slow  # make test-fast leaves these out

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "500"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
TRIED = {"arena files": 0, "task files": 0, "argument lists": 0}
EXITS: dict[int, int] = {}
names = itertools.count()


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A small knowledge base with one trained skill per primitive and C1 (ids 1-4), built once."""
    folder = tmp_path_factory.mktemp("fuzz")
    lib = Library(str(folder / "kb.db"))
    lib.train_tagged([TrainRun(f"fuzz/{t}", t) for t in ("p1", "p2", "p3", "C1")], Budget(1, 64), "inline")
    lib.close()
    return folder


def state(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def check(folder: Path, args: list[str]) -> None:
    """Run ``lifelong --db folder/kb.db ARGS`` in ``folder``, so that default outputs (``plot``'s out/*.png)
    land there, not in the clone the tests run from."""
    before = state(folder)
    with contextlib.chdir(folder):
        r = CliRunner().invoke(app, ["--db", str(folder / "kb.db"), *args])
    assert r.exception is None or isinstance(r.exception, SystemExit), (args, r.exception)
    assert r.exit_code in (0, 1, 2), (args, r.exit_code, r.output)
    EXITS[r.exit_code] = EXITS.get(r.exit_code, 0) + 1
    assert "Traceback" not in r.output, (args, r.output)
    if r.exit_code != 0:
        assert r.output.strip(), (args, "a refusal must say why")
        assert state(folder) == before, (args, "a refusal changed the knowledge base")


# --- TOML ------------------------------------------------------------------------------------------------------

def toml_value() -> st.SearchStrategy[str]:
    number = st.one_of(st.integers(-5, 5), st.floats(allow_nan=True, allow_infinity=True, width=32),
                       st.sampled_from([0.0, 2.0, -1.0, 1e9, 0.05]))
    scalar = st.one_of(number.map(_toml_number), st.text(max_size=8).map(_toml_string),
                       st.booleans().map(lambda b: str(b).lower()))
    return st.one_of(scalar, st.lists(scalar, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"))


def _toml_number(x: float) -> str:
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def toml_file(keys: list[str], tables: dict[str, list[str]]) -> st.SearchStrategy[str]:
    """TOML text: some of ``keys`` with arbitrary values, then arrays of tables whose keys come from ``tables``,
    or, now and then, arbitrary text."""
    pairs = st.lists(st.tuples(st.sampled_from(keys), toml_value()), max_size=len(keys) + 1)
    table = st.tuples(st.sampled_from(sorted(tables)), st.lists(st.tuples(st.just(None), toml_value()), max_size=4))

    @st.composite
    def build(draw) -> str:
        lines = [f"{k} = {v}" for k, v in draw(pairs)]
        for name, entries in draw(st.lists(table, max_size=3)):
            lines.append(f"[[{name}]]")
            lines += [f"{draw(st.sampled_from(tables[name]))} = {v}" for _, v in entries]
        return "\n".join(lines) + "\n"

    return st.one_of(build(), st.text(max_size=60))


def dumps(data: dict) -> str:
    """A small TOML writer for the shapes arena and task files have (scalars, arrays, arrays of tables)."""
    def value(v) -> str:
        if isinstance(v, bool):
            return str(v).lower()
        if isinstance(v, (int, float)):
            return _toml_number(v)
        if isinstance(v, str):
            return _toml_string(v)
        return "[" + ", ".join(value(x) for x in v) + "]"

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, (dict, list)) or
             (isinstance(v, list) and not any(isinstance(x, dict) for x in v))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{kk} = {value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and any(isinstance(x, dict) for x in v):
            for table in v:
                lines += [f"[[{k}]]"] + [f"{kk} = {value(vv)}" for kk, vv in table.items()]
    return "\n".join(lines) + "\n"


LEAF = st.one_of(st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True, width=32), st.text(max_size=6),
                 st.booleans(), st.lists(st.floats(-1, 3, width=32), max_size=3),
                 st.sampled_from([0.0, 2.0, 1.99, 0.01, -0.1, "box", "circle", "Training_Arena_1", "gL", "p1"]))


@st.composite
def mutated(draw, template: dict) -> str:
    """``template`` (a valid file) with one to three edits: a value replaced, a key dropped or added, an entry of
    an array of tables changed, dropped or duplicated. Most such files are one step from valid."""
    import copy

    data = copy.deepcopy(template)
    for _ in range(draw(st.integers(1, 3))):
        target = data
        tables = [k for k, v in data.items() if isinstance(v, list) and v and isinstance(v[0], dict)]
        if tables and draw(st.booleans()):
            entries = data[draw(st.sampled_from(tables))]
            i = draw(st.integers(0, len(entries) - 1))
            action = draw(st.sampled_from(["edit", "drop", "copy"]))
            if action == "drop":
                entries.pop(i)
                continue
            if action == "copy":
                entries.append(copy.deepcopy(entries[i]))
                continue
            target = entries[i]
        keys = sorted(target)
        action = draw(st.sampled_from(["replace", "drop", "add"]))
        if action == "replace" and keys:
            target[draw(st.sampled_from(keys))] = draw(LEAF)
        elif action == "drop" and keys:
            target.pop(draw(st.sampled_from(keys)))
        else:
            target[draw(st.sampled_from(["extra", "radius", "size", "center", "kind", "name"]))] = draw(LEAF)
    return dumps(data)


def arena_template() -> dict:
    import tomllib

    return tomllib.loads((Path(__file__).resolve().parents[2] / "arenas" / "data" / "Test_Arena_4.toml").read_text())


TASK_TEMPLATES = [
    {"name": "fz", "reward": "lifelong.rewards:avoid_black", "features": ["gL", "gC"], "arena": "Training_Arena_3"},
    {"name": "fz", "and": ["p1", "p2", "p3"], "arena": "Test_Arena_1"},
]

ARENA_KEYS = ["name", "description", "size", "blue_robot", "bogus"]
ARENA_TABLES = {"obstacles": ["kind", "center", "size", "radius", "extra"],
                "black_regions": ["kind", "center", "size", "radius"], "blue_robot": ["start", "speed"]}


@FUZZ
@given(text=st.one_of(toml_file(ARENA_KEYS, ARENA_TABLES), mutated(arena_template())))
def test_arena_files(library, text):
    TRIED["arena files"] += 1
    arena = library / "arena.toml"
    arena.write_text(text)
    try:
        check(library, ["add-task", f"fz{next(names)}", "--reward", "lifelong.rewards:avoid_black", "--features",
                        "gL", "--arena", str(arena)])
    finally:
        arena.unlink()


TASK_KEYS = ["name", "description", "reward", "features", "arena", "test_arena", "and", "bogus"]


@FUZZ
@given(text=st.one_of(toml_file(TASK_KEYS, {"and": ["name"]}), *(mutated(t) for t in TASK_TEMPLATES)),
       name=st.sampled_from(["p1", "C1", "fz", "X", ""]))
def test_task_files(library, text, name):
    TRIED["task files"] += 1
    task = library / "task.toml"
    task.write_text(text)
    try:
        check(library, ["add-task", name or f"fz{next(names)}", "--from-file", str(task)])
    finally:
        task.unlink()


# --- argument lists --------------------------------------------------------------------------------------------

VALUES = ["p1", "p2", "p3", "C1", "C4", "nope", "1", "2", "4", "99", "0", "-1", "x", "nan", "1.5", "--",
          "Test_Arena_4", "Nowhere", "fuzz/p1", "fuzz/nope", "inline", "slurm", "lifelong.rewards:avoid_black",
          "os:system", "gL", "zz", "ensemble", "task-arithmetic", "7", "true", "3000000000", str(2**63)]
OPTIONS = ["--episodes", "--steps", "--trials", "--seed", "--arena", "--representation", "--executor", "--workers",
           "--n-steps", "--gamma", "--weight-init", "--grad-clip", "--method", "--weights", "--fine-tune", "--and",
           "--reward", "--features", "--random", "--json", "--task", "--reuse", "--non-scaffolded", "--train-missing",
           "--bogus", "--help", "--no-wait", "--on"]
COMMANDS = [["add-task"], ["train"], ["compose"], ["evaluate"], ["report"], ["show"], ["plot", "curves"],
            ["plot", "trajectory"], ["nope"], []]
SMALL = {"--episodes": "1", "--steps": "16", "--trials": "1", "--fine-tune": "1"}
"""Budgets are kept tiny (a drawn one is replaced), so that a valid command finishes in moments."""
BUDGETS = {"train": ["--episodes", "--steps", "--trials"], "compose": ["--episodes", "--steps"],
           "evaluate": ["--episodes", "--steps", "--trials"]}
"""The budget options each training or testing command takes, appended when not drawn."""


VALID = [["train", "p1", "--episodes", "1", "--steps", "16"], ["compose", "C1", "--method", "1"],
         ["compose", "C4", "--method", "ensemble", "--fine-tune", "1"], ["evaluate", "C1", "--json"],
         ["evaluate", "fuzz/p1", "--random"], ["report", "--task", "C1"], ["show", "2", "--json"], ["show", "C1"],
         ["plot", "curves", "1", "2"], ["plot", "trajectory", "3", "--steps", "20"],
         ["add-task", "fz", "--reward", "lifelong.rewards:avoid_black", "--features", "gL", "--arena",
          "Training_Arena_3"], ["compose", "C1", "--weights", "0.5", "--weights", "0.5"]]
"""Commands that succeed on the fuzz library; half the argument lists are one of these with a few words
changed, inserted or dropped."""


@st.composite
def argument_list(draw) -> list[str]:
    if draw(st.booleans()):
        words = list(draw(st.sampled_from(VALID)))
        for _ in range(draw(st.integers(0, 2))):
            i = draw(st.integers(0, len(words)))
            action = draw(st.sampled_from(["replace", "insert", "drop"]))
            if action == "insert" or i == len(words):
                words.insert(i, draw(st.sampled_from(OPTIONS + VALUES)))
            elif action == "replace":
                words[i] = draw(st.sampled_from(OPTIONS + VALUES))
            elif len(words) > 1:
                words.pop(i)
    else:
        words = list(draw(st.sampled_from(COMMANDS)))
        for _ in range(draw(st.integers(0, 6))):
            words.append(draw(st.sampled_from(OPTIONS + VALUES)))
    out = []
    for i, word in enumerate(words):
        if i and words[i - 1] in SMALL and word.lstrip("-").isdigit() and int(word) > 2:
            word = SMALL[words[i - 1]]
        out.append(word)
    if out and out[0] in BUDGETS:
        out += [f for k in BUDGETS[out[0]] if k not in out for f in (k, SMALL[k])]
        if out[0] == "train" and "--executor" not in out:
            out += ["--executor", "inline"]
    return out


@FUZZ
@given(args=argument_list())
def test_argument_lists(library, args):
    TRIED["argument lists"] += 1
    check(library, args)


def teardown_module() -> None:
    exits = ", ".join(f"{n} exit {code}" for code, n in sorted(EXITS.items()))
    print(f"\nfuzzed: {', '.join(f'{n} {what}' for what, n in TRIED.items())} ({sum(TRIED.values())} in all: {exits})")
