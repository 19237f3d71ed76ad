import json

import pytest

from lifelong import Budget, Library, TrainRun
from lifelong.errors import InputError
from lifelong.rooms.scheduler import TrainJob
from lifelong.rooms.views import EvaluationSummary, SkillInfo, TaskView
from lifelong.tasks import builtin_tasks


@pytest.fixture
def lib(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    lib.add_builtin_tasks()
    return lib


def test_views_are_typed_records_with_plain_data(lib):
    ids = lib.train_tagged([TrainRun("x/p1/t0", "p1")], Budget(1, 128), "inline")
    skill = ids["x/p1/t0"]
    summary = lib.evaluate(skill, trials=2, episodes=1, steps=20)
    assert isinstance(summary, EvaluationSummary) and summary.skill == skill and len(summary.per_trial) == 2
    report = lib.report()
    assert all(isinstance(t, TaskView) for t in report)
    p1 = next(t for t in report if t.name == "p1")
    assert p1.skills[0].budget == "1x128" and p1.skills[0].last_evaluation.trials == 2
    json.dumps([t.to_dict() for t in report])  # plain data all the way down
    info = lib.skill_info(skill)
    assert isinstance(info, SkillInfo) and info.tag == "x/p1/t0" and info.run.episodes == 1
    assert "curve" not in lib.task_info("p1").to_dict()["skills"][0]


def test_checkpoint_names_keep_their_form():
    job = TrainJob(builtin_tasks()["p1"], 2, Budget(20, 5000), seed=3, scaffolded=False)
    assert job.name == "p1-rep2-test-seed3-20x5000-n8-g0.9"


def test_the_bench_functions_live_in_lifelong_bench():
    import lifelong

    assert "bench_env" not in lifelong.__all__ and not hasattr(lifelong, "bench_env")
    assert callable(lifelong.bench.bench_env)


@pytest.mark.parametrize("call, message", [
    (lambda lib: Budget(1.5, 100), "whole numbers of episodes"),
    (lambda lib: Budget("20", 100), "whole numbers of episodes"),
    (lambda lib: lib.train("p1", budget=(1, 100)), r"a budget must be a lifelong.Budget\(episodes, steps\)"),
    (lambda lib: lib.train("p1", budget=Budget(1, 100), seed=-1), "non-negative integer"),
    (lambda lib: lib.train("p1", budget=Budget(1, 100), representation=9), "representation must be 1"),
    (lambda lib: lib.train("p1", budget=Budget(1, 100), trials=2, workers=0), "workers must be at least 1"),
    (lambda lib: lib.evaluate_random("p1", trials=-1), "trials must be a whole number >= 1, got -1"),
    (lambda lib: lib.evaluate_random("p1", steps=2.5), "steps must be a whole number >= 1, got 2.5"),
    (lambda lib: lib.evaluate_random("p1", seed=-3), "seed must be a non-negative integer"),
    (lambda lib: lib.compose("C1", "1", ["a", "b"], True, None, Budget(1, 50)), "coefficients must be numbers"),
    (lambda lib: lib.plot_curves([], "x.png"), "name at least one trained skill"),
])
def test_the_python_api_refuses_what_the_cli_refuses(tmp_path, call, message):
    """An API caller gets the InputError a CLI user gets, not numpy's or a worker's error."""
    with pytest.raises(InputError, match=message):
        call(Library(str(tmp_path / "kb.db")))


def test_a_fine_tuning_can_change_its_robots_and_learning_rate(tmp_path):
    """FineTuning overrides the start's robots and learning rate (by default FEW_ROBOTS's), and the stored
    skill records what it ran with; everything else stays the start's. FineTuning() keeps the start's."""
    from lifelong import FEW_ROBOTS, FineTuning

    lib = Library(str(tmp_path / "kb.db"))
    start = lib.train("p1", budget=Budget(1, 128), executor="inline")[0]
    tuned = lib.fine_tune(start, Budget(1, 128))
    before, after = (lib.store.skill_info(k).hyperparameters for k in (start, tuned))
    assert (after["robots"], after["learning_rate"]) == (4, 0.005) and before["robots"] == 32
    assert lib.store.skill_info(lib.fine_tune(start, Budget(1, 128), settings=FEW_ROBOTS)).hyperparameters == after
    assert {k: v for k, v in after.items() if k not in ("robots", "learning_rate")} == \
        {k: v for k, v in before.items() if k not in ("robots", "learning_rate")}
    plain = lib.fine_tune(start, Budget(1, 128), settings=FineTuning())
    assert lib.store.skill_info(plain).hyperparameters == before
    for bad in ({"robots": 0}, {"robots": 2.5}, {"learning_rate": float("nan")}, {"learning_rate": float("inf")},
                {"learning_rate": -0.1}, {"learning_rate": "fast"}):
        with pytest.raises(InputError, match="fine-tuning"):
            FineTuning(**bad)
