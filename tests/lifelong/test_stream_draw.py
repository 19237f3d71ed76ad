"""A stream drawn, not listed: k primitives, then M ANDs of 2 to 4 of them, drawn with a seed; the same seed
gives the same stream, a bad draw is refused in one line naming the file and key with nothing stored, and a
drawn stream runs end to end (tiny scale)."""

from __future__ import annotations

import pytest

from lifelong import Library
from lifelong.experiments import SCALES, markdown, stream
from lifelong.experiments.stream import read_stream
from tests.helpers import invoke, snapshot, tiny_scale

DRAW = """name = "drawn"
[draw]
primitives = ["p1", "p2", "p3", "../../lifelong/data/kinds/seek-light.toml"]
compounds = {compounds}
sizes = [{low}, {high}]
and_reward = "{reward}"
seed = {seed}
arena = "Mixed_Test_Arena"
"""


def drawn(tmp_path, compounds=6, low=2, high=3, reward="mean", seed=0, name="s.stream.toml"):
    path = tmp_path / name
    path.write_text(DRAW.format(compounds=compounds, low=low, high=high, reward=reward, seed=seed)
                    .replace("../../lifelong/data/kinds/", str(_kinds()) + "/"))
    return path


def _kinds():
    from pathlib import Path

    return Path(__file__).resolve().parents[2] / "lifelong" / "data" / "kinds"


def test_the_same_seed_draws_the_same_stream_and_another_seed_another(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    first = [t.name for t in read_stream(drawn(tmp_path), lib).tasks]
    again = [t.name for t in read_stream(drawn(tmp_path), lib).tasks]
    other = [t.name for t in read_stream(drawn(tmp_path, seed=1, name="o.stream.toml"), lib).tasks]
    assert first == again and first != other and sorted(first) != sorted(first[:4]) and len(first) == 4 + 6
    assert first[:4] == ["p1", "p2", "p3", "seek-light"]  # the primitives first
    compounds = read_stream(drawn(tmp_path), lib).tasks[4:]
    sets = [frozenset(t.constituent_names) for t in compounds]
    assert len(set(sets)) == 6 and all(2 <= len(s) <= 3 for s in sets)
    by_name = {frozenset(t.constituent_names): t.name for t in compounds}
    assert by_name.get(frozenset({"p1", "p3"}), "C1") == "C1"  # a set the library has an AND of is that task
    by_min = read_stream(drawn(tmp_path, reward="min", name="m.stream.toml"), lib).tasks[4:]
    assert all(t.and_reward == "min" for t in by_min) and "C1" not in [t.name for t in by_min]
    assert lib.tasks() == []  # reading a stream stores nothing


@pytest.mark.parametrize("change,needle", [
    ({"compounds": 11}, "draw.compounds asks for 11, and 4 primitives make 10 compounds of 2 to 3"),
    ({"low": 1}, "draw.sizes [1, 3]: a compound has from 2 to the 4 primitives listed"),
    ({"high": 5}, "draw.sizes [2, 5]"),
    ({"reward": "max"}, "draw.and_reward"),
    ({"seed": -1}, "draw.seed"),
], ids=["too-many", "size-1", "size-above-k", "and-reward", "seed"])
def test_a_bad_draw_is_refused_in_one_line_naming_the_file_and_key(tmp_path, change, needle):
    path = drawn(tmp_path, **change)
    before = snapshot(tmp_path)
    r = invoke(tmp_path / "kb.db", "experiment", "stream", "--stream", str(path), "--scale", "quick")
    error = r.output.strip().splitlines()[-1]  # after the line that says the experiment starts
    assert r.exit_code == 2 and error.startswith(f"error: {path}: ") and needle in error, r.output
    assert snapshot(tmp_path) == before


def test_an_unknown_primitive_both_forms_and_an_arena_that_lacks_a_sensors_object_are_refused(tmp_path):
    cases = {
        "unknown.stream.toml": ('[draw]\nprimitives = ["p1", "p9"]\ncompounds = 1\nsizes = [2, 2]\n',
                                "draw.primitives[1]: unknown task 'p9'"),
        "both.stream.toml": ('tasks = ["p1"]\n[draw]\nprimitives = ["p1", "p2"]\ncompounds = 1\nsizes = [2, 2]\n',
                             "lists its tasks (tasks = [...]) or draws them ([draw]): one of the two"),
        "compound.stream.toml": ('[draw]\nprimitives = ["p1", "C1"]\ncompounds = 1\nsizes = [2, 2]\n',
                                 "draw.primitives[1] C1 is an AND"),
        "dark.stream.toml": (f'[draw]\nprimitives = ["p1", "{_kinds()}/seek-light.toml"]\ncompounds = 1\n'
                             'sizes = [2, 2]\narena = "Test_Arena_4"\n', "which lacks what the light sensor reads"),
    }
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        before = snapshot(tmp_path)
        r = invoke(tmp_path / "kb.db", "experiment", "stream", "--stream", str(tmp_path / name), "--scale", "quick")
        assert r.exit_code == 2 and needle in r.output and snapshot(tmp_path) == before, (name, r.output)


def test_the_built_in_long_streams_draw_24_compounds_of_6_primitives_each(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    for name in ("paper-long", "paper-long-min", "burger-long", "burger-long-min"):
        tasks = read_stream(name, lib).tasks
        assert len(tasks) == 30 and all(t.kind == "primitive" for t in tasks[:6])
        assert len({frozenset(t.constituent_names) for t in tasks[6:]}) == 24
        assert all(t.and_reward == ("min" if name.endswith("min") else "mean") for t in tasks[6:])


@pytest.mark.slow
def test_a_built_in_long_min_stream_runs_at_a_tiny_scale_with_its_intervals_hit_rate_and_doability(tmp_path,
                                                                                                  monkeypatch):
    monkeypatch.setitem(SCALES, "tiny", tiny_scale(1, 256, 2, 1, 40))
    with Library(str(tmp_path / "kb.db")) as lib:
        result = stream(lib, "tiny", "inline", path="paper-long-min")
    rows = result["rows"]
    assert len(rows) == 30 and [r["kind"] for r in rows[6:]] == ["and"] * 24
    assert all(len(r["steps_per_trial"]["library"]) == 2 for r in rows)
    low, high = result["intervals"]["saving"]
    assert low <= result["ratio_scratch_to_library"] <= high
    curve = result["amortization"]
    assert [c["tasks"] for c in curve] == list(range(1, 31)) and curve[-1]["saving"] == pytest.approx(
        result["ratio_scratch_to_library"])
    zero = result["zero_shot"]
    assert zero["tried"] == 2 * 24 and 0 <= zero["met"] <= zero["tried"]
    assert sum(h["tried"] for h in zero["by_operator"].values()) == zero["tried"]
    assert all(r["doable"] is None for r in rows[:6]) and all(r["doable"]["arena"] == "Mixed_Test_Arena"
                                                              for r in rows[6:])
    flagged = {d["task"] for d in result["degenerate"]}
    assert flagged == {r["task"] for r in rows[6:] if not r["doable"]["ok"]}
    assert all(d["why"] for d in result["degenerate"])  # a flagged compound always says why
    table = markdown(result)
    caption = table.splitlines()[0]
    assert "95 % interval" in caption and "Zero-shot hit rate" in caption
    assert not flagged or ("DEGENERATE" in caption and all(name in caption for name in flagged))
    for r in rows[6:]:  # the doable column names what a flagged compound's skill misses
        line = next(line for line in table.splitlines() if f"| {r['task']} |" in line)
        assert line.rstrip(" |").endswith("yes") == r["doable"]["ok"]
