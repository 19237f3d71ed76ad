"""The composition limit: a limit file is checked before anything is stored (unknown tasks, compounds, sizes,
operators, an arena that lacks what a primitive needs), known ANDs are reused as themselves, and a tiny run
gives a row per compound and a band per size."""

import pytest

from lifelong import Library
from lifelong.errors import InputError
from lifelong.experiments import SCALES, limit, read_limit
from tests.helpers import snapshot, tiny_scale

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
ARENA = ROOT / "examples" / "limit" / "Everything_Arena.toml"


def write(tmp_path, text: str):
    (tmp_path / "Everything_Arena.toml").write_text(ARENA.read_text())
    path = tmp_path / "limit.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ('primitives = ["p1", "p9"]\narena = "Test_Arena_4"', "unknown task 'p9'"),
    ('primitives = ["p1", "C1"]\narena = "Test_Arena_4"', "C1 is an AND"),
    ('primitives = ["p1", "p1"]\narena = "Test_Arena_4"', "listed twice"),
    ('primitives = ["p1"]\narena = "Test_Arena_4"', "primitives"),
    ('primitives = ["p1", "p3"]\narena = "Test_Arena_4"\nsizes = [3]', "sizes [3] are not between 2 and the 2"),
    ('primitives = ["p1", "p3"]\narena = "Test_Arena_4"\noperators = ["avg"]', "unknown operator 'avg'"),
    ('primitives = ["p1", "p3"]\narena = "Nowhere"', "arena"),
    ('primitives = ["p1", "p3"]', "arena"),
    ('primitives = ["p1", "p3"]\narena = "Test_Arena_4"\nsample = 0', "sample"),
    ('primitives = ["p1", "p3"]\narena = "Test_Arena_4"\nand_reward = "max"', "and_reward"),
])
def test_a_bad_limit_file_is_refused_naming_the_problem(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        read_limit(path, Library(str(tmp_path / "kb.db")))


def test_an_arena_without_what_a_constituent_needs_is_refused_before_anything_is_stored(tmp_path):
    (tmp_path / "kb").mkdir()
    lib = Library(str(tmp_path / "kb" / "kb.db"))
    lib.report()
    before = snapshot(tmp_path / "kb")
    # p2 follows the blue robot and p1-dark reads the floor: Training_Arena_1 has neither
    (tmp_path / "x.toml").write_text('name = "p1-dark"\nreward = "lifelong.rewards:avoid_black"\n'
                                     'features = ["gL", "gC", "gR"]\narena = "Training_Arena_3"\n')
    path = write(tmp_path, 'primitives = ["p2", "x.toml"]\narena = "Training_Arena_1"')
    with pytest.raises(InputError, match=r"which lacks a blue robot \(c\) for p2; black floor \(gL, gC, gR\) for "
                                         "p1-dark; add what is missing"):
        limit(lib, "quick", "inline", path=path)
    assert snapshot(tmp_path / "kb") == before


def test_known_ands_are_themselves_and_new_ones_train_in_the_file_arena(tmp_path):
    path = write(tmp_path, 'primitives = ["p1", "p2", "p3"]\narena = "Everything_Arena.toml"\nsample = 2\n')
    plan = read_limit(path, Library(str(tmp_path / "kb.db")))
    assert [(c.size, c.new) for c in plan.compounds] == [(2, False), (2, False), (3, False)]
    assert {c.task.name for c in plan.compounds} <= {"C1", "C2", "C3", "C4"}
    (tmp_path / "open.toml").write_text('name = "p1-open"\nreward = "lifelong.rewards:avoid_obstacles"\n'
                                        'features = ["pL", "pR"]\narena = "Training_Arena_1"\n')
    path = write(tmp_path, 'primitives = ["p3", "open.toml"]\narena = "Everything_Arena.toml"\n')
    (compound,) = read_limit(path, Library(str(tmp_path / "kb.db"))).compounds
    assert compound.new and compound.task.name == "and-p3-p1-open"
    assert compound.task.resolve_arena(None).name == "Everything_Arena"


def test_a_tiny_limit_run_gives_a_row_per_compound_and_a_band_per_size(tmp_path, monkeypatch):
    monkeypatch.setitem(SCALES, "tiny", tiny_scale(2, 1_000, 2, 1, 300))
    monkeypatch.setattr("lifelong.composition.value.SCALE_RATIO", 1.0)  # every pair of critics "differs": refused
    (tmp_path / "open.toml").write_text('name = "p1-open"\nreward = "lifelong.rewards:avoid_obstacles"\n'
                                        'features = ["pL", "pR"]\narena = "Training_Arena_1"\n')
    path = write(tmp_path, 'name = "tiny"\nprimitives = ["p3", "open.toml", "p2"]\narena = "Everything_Arena.toml"\n'
                           'sizes = [2, 3]\nsample = 1\noperators = ["1", "and-min"]\n')
    lib = Library(str(tmp_path / "kb.db"))
    result = limit(lib, "tiny", "inline", path=path)
    assert [b["size"] for b in result["by_size"]] == [2, 3] and len(result["rows"]) == 2
    row = result["rows"][0]
    assert set(row["zero_shot"]) == {"m1", "and-min"} and row["best_constituent"]["task"] in row["constituents"]
    assert row["zero_shot"]["and-min"] is None and "different scales" in row["refused"]["and-min"]
    assert row["zero_shot"]["m1"] is not None
    assert 0 <= row["fine_tune"]["fraction"] <= 1
    band = result["by_size"][1]["lines"]["m1"]
    assert band["min"] <= band["mean"] <= band["max"]
    from lifelong.experiments import markdown

    assert "mean of 1" in markdown(result) and "refused" in markdown(result)


def test_a_limit_of_min_ands_builds_them_by_the_min_and_the_built_in_one_reads(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    plan = read_limit(write(tmp_path, 'primitives = ["p1", "p3"]\narena = "Test_Arena_4"\nand_reward = "min"'), lib)
    assert [(c.task.name, c.task.and_reward, c.new) for c in plan.compounds] == [("and-min-p1-p3", "min", True)]
    built_in = read_limit("paper-long-min", lib)
    assert len(built_in.compounds) == 9 and {c.task.and_reward for c in built_in.compounds} == {"min"}
    assert lib.tasks() == []
