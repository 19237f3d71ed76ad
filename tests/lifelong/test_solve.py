"""solve: reuse before composition, composition before fine-tuning, scratch last; a cap that stops it says so;
a second call spends nothing. The stream experiment on top of it: checks first, then a resumable run."""

import json
import math

import pytest

from lifelong import Budget, Library
from lifelong.errors import InputError
from lifelong.experiments import read_stream, stream
from lifelong.rooms.solve import Check, Limits, SolveRequest, choose_operator
from lifelong.rooms.store import CompositionScore
from tests.helpers import small_library

CHECK = Check(trials=2, episodes=1, steps=300)
LIMITS = Limits(increment=1_000, cap=4_000, fine_tune_cap=2_000)


def skill_count(lib: Library) -> int:
    return sum(len(t.skills) for t in lib.report())


@pytest.fixture
def lib(tmp_path):
    return small_library(tmp_path / "kb.db", ("p1", "p3"), Budget(2, 1_000))


@pytest.mark.parametrize("bad", [dict(increment=0), dict(cap=-5), dict(increment=10, cap=5),
                                 dict(fine_tune_cap=-1), dict(fine_tune_cap=10**9)])
def test_limits_refuse_what_cannot_be_spent(bad):
    with pytest.raises(InputError):
        Limits(**bad)


def test_the_operator_is_the_one_that_won_most_compounds_of_that_size():
    scores = [CompositionScore("C1", 2, "1", 0.1), CompositionScore("C1", 2, "and-min", 0.2),
              CompositionScore("C3", 2, "and-min", 0.3), CompositionScore("C3", 2, "1", 0.1),
              CompositionScore("C4", 3, "1", 0.5), CompositionScore("C4", 3, "2", 0.9)]
    assert choose_operator(scores, 2)[0] == "and-min"
    assert choose_operator(scores, 3)[0] == "1"  # method #2 reads representation #2, which solve never trains
    assert choose_operator(scores, 5) == ("1", "no stored evaluation of a composed AND of 5: the paper's method #1")


def test_an_and_by_the_min_takes_and_min_unless_its_own_kind_of_compound_says_otherwise():
    by_mean = [CompositionScore("C1", 2, "1", 0.9), CompositionScore("C1", 2, "and-min", 0.1)]
    assert choose_operator(by_mean, 2)[0] == "1"
    chosen, why = choose_operator(by_mean, 2, and_reward="min")  # evidence on mean-ANDs says nothing of min-ANDs
    assert chosen == "and-min" and why.startswith("no stored evaluation of a composed AND by the min of 2")
    by_min = [CompositionScore("m", 2, "1", 0.9, and_reward="min"), CompositionScore("m", 2, "and-min", 0.1,
                                                                                      and_reward="min")]
    assert choose_operator(by_min, 2, and_reward="min")[0] == "1"


def test_an_easy_target_is_met_by_composition_and_a_second_call_spends_nothing(lib):
    solver = lib.solver(CHECK, LIMITS, "inline")
    random = solver.rewards(lib.task("C1"), [None])[0]
    first = lib.solve("C1", target_reward=random - 1e6, check=CHECK, limits=LIMITS, executor="inline")
    assert first.met and first.steps == 0
    assert {h.action for h in first.history} >= {"compose", "constituent"}
    assert lib.store.skill_task(first.skill) == "C1"  # never a constituent's own skill
    count = skill_count(lib)
    again = lib.solve("C1", target_reward=random - 1e6, check=CHECK, limits=LIMITS, executor="inline")
    assert again.met and again.steps == 0 and again.check_steps == 0
    assert [h.action for h in again.history] == ["reuse"] and skill_count(lib) == count


def test_an_unreachable_target_stops_at_the_cap_after_fine_tuning_then_scratch(lib):
    sol = lib.solve("C1", target_reward=1e9, check=CHECK, limits=LIMITS, executor="inline")
    assert not sol.met and "cap of 4,000 steps" in sol.verdict
    trained = [h for h in sol.history if h.steps]
    assert [h.action for h in trained] == ["fine-tune"] * 2 + ["scratch"] * 2
    # each increment of 1,000 steps trains whole updates: 31 of 4 robots x 8 steps (fine-tuning), 4 of 32 x 8
    # (scratch: its second increment goes on with scratch's own learner, not the fine-tuning settings)
    assert [h.steps for h in trained] == [992, 992, 1_024, 1_024]
    assert [h.total_steps for h in trained] == [992, 1_984, 3_008, 4_032] and sol.steps == 4_032
    assert all(h.steps == lib.store.trained_steps(h.skill) for h in trained)
    fine_tuned = lib.skill_info(trained[1].skill)
    assert [(p.skill, p.role) for p in fine_tuned.parents] == [(trained[0].skill, "fine-tuned-from")]
    assert sol.skill == max(sol.history, key=lambda h: h.reward if h.action != "constituent" else -math.inf).skill


def test_a_primitive_with_nothing_to_reuse_is_learned_from_scratch_in_increments(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    sol = lib.solver(CHECK, LIMITS, "inline").solve([SolveRequest("p1", -1e9, seed=3, known={})])[0]
    assert sol.met and sol.steps == 1_024 and [h.action for h in sol.history] == ["scratch"]  # 4 updates of 256
    assert lib.skill_info(sol.skill).origin == "trained"


def test_solve_trains_the_missing_constituents_first(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    sol = lib.solve("C1", target_reward=-1e9, check=CHECK, limits=LIMITS, executor="inline",
                    constituent_budget=Budget(1, 500))
    trained = [h for h in sol.history if h.action == "train-constituent"]
    assert [lib.skill_info(h.skill).task for h in trained] == ["p1", "p3"] and sol.met
    assert [h.steps for h in trained] == [512, 512]  # Budget(1, 500): 2 updates of 32 robots x 8 steps
    assert sol.steps == 1_024 + sum(h.steps for h in sol.history if h.action != "train-constituent")
    again = lib.solve("C1", target_reward=-1e9, check=CHECK, limits=LIMITS, executor="inline")
    assert not [h for h in again.history if h.action == "train-constituent"] and again.steps == 0


def test_refusals_store_nothing(lib, tmp_path):
    count = skill_count(lib)
    with pytest.raises(InputError, match="learned from scratch as its reference"):
        lib.solve("C1", target=0.95, check=CHECK, limits=LIMITS)
    with pytest.raises(InputError, match="either as a normalized score"):
        lib.solve("C1", check=CHECK, limits=LIMITS)
    with pytest.raises(InputError, match="finite"):
        lib.solve("C1", target_reward=float("nan"), check=CHECK, limits=LIMITS)
    assert skill_count(lib) == count


@pytest.mark.parametrize("text, message", [
    ('tasks = ["p1", "C1"]', "C1 arrives before its constituent p3; list p3 earlier"),
    ('tasks = ["p1", "p9"]', "unknown task 'p9'"),
    ("tasks = []", "tasks"),
    ('tasks = "p1"', "tasks"),
    ('tasks = ["p1"]\nspeed = 3', "speed"),
    ('tasks = ["p1"]\ntarget = 0', "target"),
    ('tasks = ["p1"]\ntarget = nan', "target: Input should be a finite number"),
    ("tasks = [", "not valid TOML"),
])
def test_a_bad_stream_is_refused_naming_the_problem(tmp_path, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace("[", r"\[")):
        read_stream(path, Library(str(tmp_path / "kb.db")))


def test_a_stream_task_file_may_build_on_an_earlier_one(tmp_path):
    (tmp_path / "mine.toml").write_text('name = "p1-open"\nreward = "lifelong.rewards:avoid_obstacles"\n'
                                        'features = ["pL", "pR"]\narena = "Training_Arena_1"\n')
    (tmp_path / "both.toml").write_text('name = "C9"\nand = ["p1-open", "p3"]\n')
    (tmp_path / "s.toml").write_text('tasks = ["p3", "mine.toml", "both.toml"]\n')
    plan = read_stream(tmp_path / "s.toml", Library(str(tmp_path / "kb.db")))
    assert [t.name for t in plan.tasks] == ["p3", "p1-open", "C9"] and plan.name == "s"


@pytest.mark.slow
def test_the_stream_runs_both_arms_and_a_rerun_trains_nothing(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "tiny"\ntasks = ["p1", "p3", "C1", "p1"]\n')
    lib = Library(str(tmp_path / "kb.db"))
    result = stream(lib, "quick", "process", 2, path=path)
    json.dumps(result)
    rows = result["rows"]
    assert [r["task"] for r in rows] == ["p1", "p3", "C1", "p1"]
    assert rows[3]["steps"]["library"] == 0 and rows[3]["how"] == {"reuse": 5}  # the library has p1 already
    assert rows[0]["steps"]["library"] == rows[0]["steps"]["scratch"]  # nothing to reuse: the same runs
    assert result["totals"]["full"] == 4 * 102_400  # what the runs trained: 20 episodes of 20 updates of 32 x 8
    assert result["cumulative"]["library"][-1] == result["totals"]["library"]
    assert all(0 <= r["auc"]["library"] <= 1 for r in rows)
    count = skill_count(lib)
    again = stream(lib, "quick", "process", 2, path=path)
    assert skill_count(lib) == count
    assert again["rows"] == rows
    finer = stream(lib, "quick", "process", 2, path=path, increment=2_500)  # solve's runs anew, stored apart
    assert finer["limits"]["increment"] == 2_500 and skill_count(lib) > count
    assert [r["steps"]["full"] for r in finer["rows"]] == [r["steps"]["full"] for r in rows]  # the same references
    assert lib.skill_id_by_tag("quick/stream-tiny-every2500/scratch/t0/0-p1/0-scratch") is not None
    from lifelong.experiments import figures

    assert [p.name for p in figures(finer, tmp_path)] == ["stream_tiny_quick-every2500.png"]  # not the default's


def test_a_constituent_stored_alone_is_no_evidence_for_an_operator(lib):
    """solve's ``alone`` skill is method 1 with a one-hot weight: evaluated, it must not count as method 1's
    score, or it would vote for method 1 whenever a constituent alone did well."""
    ids = [lib.store.latest_skill_id(name, origin="trained") for name in ("p1", "p3")]
    alone = lib.compose_skills("C1", ids, "1", [1.0, 0.0])
    composed = lib.compose_skills("C1", ids, "1")
    for skill in (alone, composed):
        lib.evaluate(skill, trials=1, episodes=1, steps=20)
    scores = [s for s in lib.store.composition_scores() if s.task == "C1"]
    assert len(scores) == 1 and scores[0].method == "1"
