import numpy as np
import pytest

from lifelong import Budget, Library
from lifelong.agents.config import A2CConfig
from lifelong.errors import InputError, LifelongError
from lifelong.rooms.scheduler import TrainJob, parallel_map, run_jobs
from lifelong.tasks import builtin_tasks

TINY = A2CConfig(robots=4, n_steps=4)


def _blows_up(readings):
    """Fine on the readings registration probes with; fails a few steps into training."""
    if (readings.facts.steps > 5).any():
        raise ZeroDivisionError("a reward that fails inside the job")
    return np.zeros(len(readings.state))


def _failing_task():
    """p1 with a reward that raises once training starts: a job that fails where it runs."""
    import lifelong

    return lifelong.primitive("p1", lifelong.register_reward(_blows_up), builtin_tasks()["p1"].features,
                              "Training_Arena_1")


def _square(x: int) -> int:
    return x * x


def test_parallel_map_backends_agree():
    assert parallel_map(_square, [1, 2, 3], "inline") == parallel_map(_square, [1, 2, 3], "process", 2) == [1, 4, 9]
    with pytest.raises(InputError, match="unknown executor"):
        parallel_map(_square, [1], "slurm")


def test_one_failing_job_does_not_lose_the_others():
    tasks = builtin_tasks()
    good = TrainJob(tasks["p1"], 1, Budget(1, 64), config=TINY)
    bad = TrainJob(_failing_task(), 1, Budget(1, 64), config=TINY)
    outcomes = run_jobs([good, bad], "inline")
    assert outcomes[0].result is not None and outcomes[1].result is None and "ZeroDivisionError" in outcomes[1].error


def test_a_bad_learner_configuration_is_refused_where_it_is_written():
    with pytest.raises(InputError, match="optimizer must be one of adam, rmsprop, got 'sgd'"):
        A2CConfig(optimizer="sgd")
    with pytest.raises(InputError, match="hidden must be a width"):
        A2CConfig(hidden=(64, 0))
    with pytest.raises(InputError, match="entropy_coef must be a finite number"):
        A2CConfig(entropy_coef=float("nan"))


def test_compose_trains_missing_once(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    lib.add_builtin_tasks()
    first = lib.compose("C1", train_missing=True, budget=Budget(1, 128), executor="inline")
    trained = [s for t in lib.report() for s in t.skills if s.origin == "trained"]
    second = lib.compose("C1", executor="inline")  # idempotent: trains nothing, and composes the same skills again
    assert len([s for t in lib.report() for s in t.skills if s.origin == "trained"]) == len(trained) == 2
    assert second == first  # into the skill already stored


def test_failures_are_reported_against_their_task(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    lib.add_builtin_tasks()
    spec = _failing_task()
    lib.add_task(spec.model_copy(update={"name": "p1-broken"}))
    with pytest.raises(LifelongError, match="p1-broken"):
        lib.train("p1-broken", budget=Budget(1, 64), config=TINY, executor="inline")


@pytest.mark.slow
def test_ray_executor_on_a_real_local_cluster(tmp_path):
    ray = pytest.importorskip("ray")
    try:
        lib = Library(str(tmp_path / "kb.db"))
        lib.add_builtin_tasks()
        ids = lib.train("p1", budget=Budget(1, 128), trials=2, executor="ray", workers=2, config=TINY)
        assert len(ids) == 2 and ray.cluster_resources().get("CPU") == 2
    finally:
        ray.shutdown()


def test_fine_tuning_starts_reach_process_workers_as_numpy(tmp_path, monkeypatch):
    """A start's tensors pickled to a worker would each hold a file descriptor (960 fine-tunings ran out of
    them); as numpy they hold none, and the fine-tuned weights are the same to the bit as inline."""
    import numpy as np

    from lifelong import FineTuneRun
    from lifelong.rooms import scheduler

    lib = Library(str(tmp_path / "kb.db"))
    start = lib.train("p1", budget=Budget(1, 256), executor="inline")[0]
    runs = [FineTuneRun(start, Budget(1, 256), seed) for seed in (3, 4)]
    inline, pooled = lib.fine_tune_many(runs, "inline"), lib.fine_tune_many(runs, "process", workers=2)
    for a, b in zip(inline, pooled):
        assert lib.store.skill_info(a).actor_sha256 == lib.store.skill_info(b).actor_sha256
    jobs = [lib.trainer.fine_tune_job(r) for r in runs]
    monkeypatch.setattr(scheduler, "run_job", lambda job, callback=None: type(job.init[0]["0.weight"]))
    assert [o.result for o in run_jobs(jobs, "process", 2)] == [np.ndarray, np.ndarray]
