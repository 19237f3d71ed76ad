import numpy as np
import pytest
from lifelong.arenas import load_arena

from lifelong import InputError, Library, experiments
from lifelong.experiments import one_sided_mwu, runner
from lifelong.experiments.runner import _shares
from lifelong.measure.trials import RANDOM, evaluate_trials
from tests.helpers import tiny_scale


def test_mann_whitney_as_the_paper_frames_it():
    low, high = list(np.arange(10.0)), list(np.arange(10.0) + 20)
    assert one_sided_mwu(low, high)["reject_h0"] and one_sided_mwu(low, high)["effect_a"] == 1.0
    assert not one_sided_mwu(high, low)["reject_h0"]


@pytest.fixture
def tiny(monkeypatch):
    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(2, 512, 2, 2, 100))
    return "tiny"


@pytest.mark.slow
@pytest.mark.usefixtures("few_distillation_steps")
def test_table3_runs_resumes_and_renders(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    result = experiments.table3(lib, tiny, executor="inline")
    rows = {r["task"]: r for r in result["rows"]}
    assert set(rows) == {"C1", "C2", "C3", "C4"}
    assert {"m1", "m2", "task-arithmetic", "ensemble", "m1 + fine-tune 10%", "m1 + fine-tune 20%"} <= set(
        rows["C1"]["variants"])
    assert set(rows["C4"]["alone"]) == {"p1 alone", "p2 alone", "p3 alone"}
    # what a careful reader checks a cell with: each trial's raw reward, its test seed, the skill tested
    assert rows["C1"]["seeds"] == [50_000, 50_001] and len(rows["C1"]["scratch"]["per_trial"]) == 2
    assert len(rows["C1"]["skills"]["m1"]) == 2 and rows["C1"]["skills"]["random"] == [None, None]
    skills = len(lib.report()[0].skills)
    again = experiments.table3(lib, tiny, executor="inline")  # resumes: nothing retrained or re-evaluated
    assert len(lib.report()[0].skills) == skills
    assert again["rows"][0]["scratch"] == result["rows"][0]["scratch"]
    assert "| C1 | m1 |" in experiments.markdown(result)
    paths = experiments.figures(result, tmp_path)  # named for the scale: a quick run leaves a paper run's alone
    assert [p.name for p in paths] == ["table3_fig11_tiny.png"] and all(p.exists() for p in paths)


def test_table2_rows_and_a_rerun_that_only_re_renders(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    result = experiments.table2(lib, tiny, executor="inline")
    assert [(r["task"], r["representation"]) for r in result["rows"]] == [
        (p, rep) for p in ("p1", "p2", "p3") for rep in (1, 2)]
    assert "p_value" in result["rows"][0]["mwu"]
    again = experiments.table2(lib, tiny, executor="inline")  # every evaluation stored: nothing left to test
    assert again["rows"] == result["rows"]


def test_another_realization_trains_and_tests_from_other_seeds_and_is_stored_apart(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    first = experiments.table2(lib, tiny, executor="inline")
    other = experiments.table2(lib, experiments.with_first_seed(tiny, 10), executor="inline")
    assert other["scale"]["name"] == "tiny-from10" and other["scale"]["first_seed"] == 10
    seeds = {lib.store.skill_info(s.id).seed for task in lib.report() for s in task.skills}
    assert seeds == {0, 1, 10, 11}  # trial i of the second realization trained from seed 10 + i
    assert other["rows"][0]["test_scaffolded"] != first["rows"][0]["test_scaffolded"]
    assert experiments.with_first_seed(tiny, 0) == tiny
    with pytest.raises(InputError, match="first-seed"):
        experiments.with_first_seed(tiny, -1)


def test_more_trials_reuse_the_first_ones_and_fewer_run_a_subset(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    two = experiments.table2(lib, tiny, executor="inline")
    trained = lib.store.skill_count()
    three = experiments.table2(lib, experiments.with_trials(tiny, 3), executor="inline")
    assert three["scale"]["name"] == tiny and three["scale"]["trials"] == 3
    assert lib.store.skill_count() == trained * 3 // 2  # only trial 2's runs are new
    row2, row3 = two["rows"][0], three["rows"][0]
    assert row3["test_scaffolded"]["per_trial"][:2] == row2["test_scaffolded"]["per_trial"]
    assert experiments.with_trials(tiny, None) == experiments.with_trials(tiny, 2) == tiny
    with pytest.raises(InputError, match="--trials must be at least 2"):
        experiments.with_trials(tiny, 1)


def test_run_tags_keep_their_form():
    from lifelong.experiments import RunTag

    assert str(RunTag.primitive("quick", "p1", False, 2, 3)) == "quick/p1/non-scaffolded/rep2/t3"
    assert str(RunTag.scratch("paper", "C1", 0)) == "paper/C1/scratch/t0"
    assert str(RunTag.composed("quick", "C4", "m1", 1)) == "quick/C4/composed-m1/t1"
    assert str(RunTag.fine_tuned("quick", "C4", 0.1, 1)) == "quick/C4/fine-tuned-10%/t1"


@pytest.mark.parametrize("other", [{"n_steps": 16}, {"gamma": 0.97}])
def test_stored_runs_with_other_hyperparameters_are_refused(tmp_path, tiny, monkeypatch, other):
    lib = Library(str(tmp_path / "kb.db"))
    experiments.table2(lib, tiny, executor="inline")
    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(2, 512, 2, 2, 100, **other))
    with pytest.raises(InputError, match="other settings"):
        experiments.table2(lib, tiny, executor="inline")


def test_another_discount_is_stored_apart(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    own = experiments.table2(lib, tiny, executor="inline")
    other = experiments.table2(lib, tiny, executor="inline", gamma=0.97)  # not refused: its runs are its own
    assert (own["scale"]["name"], other["scale"]["name"]) == ("tiny", "tiny-gamma0.97")
    assert other["scale"]["gamma"] == 0.97
    tags = ("tiny/p1/scaffolded/rep1/t0", "tiny-gamma0.97/p1/scaffolded/rep1/t0")
    assert None not in (ids := [lib.skill_id_by_tag(t) for t in tags]) and ids[0] != ids[1]


def test_test_phase_shares_are_equal_and_ordered():
    assert _shares(list(range(9)), 2) == [[0, 1, 2, 3, 4], [5, 6, 7, 8]]
    assert _shares(list(range(9)), 3) == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    assert _shares([], 2) == []
    assert [len(share) for share in _shares(list(range(300)), 2)] == [100, 100, 100]  # at most SHARE_ROBOTS


def test_a_test_phase_cut_short_keeps_the_shares_that_finished(tmp_path, tiny, monkeypatch):
    """Each share's evaluations are stored as it finishes: after a failure in the second share, a rerun tests
    only the robots of the shares that did not finish, and scores as an uninterrupted run does."""
    lib = Library(str(tmp_path / "kb.db"))
    exp = experiments.Experiment(lib, experiments.scale_named(tiny), "inline", 1)
    p1 = exp.train([exp.run(experiments.RunTag.primitive(tiny, "p1", True, 1, i), 1) for i in range(2)])
    groups = {"C1": experiments.Group("C1", list(p1.values())), "C3": experiments.Group("C3", list(p1.values()))}
    monkeypatch.setattr(runner, "SHARE_ROBOTS", 1)
    ran, real = [], runner._run_share

    def second_fails(share):
        ran.append(share.seeds)
        if len(ran) == 2:
            raise KeyboardInterrupt
        return real(share)

    monkeypatch.setattr(runner, "_run_share", second_fails)
    with pytest.raises(KeyboardInterrupt):
        exp.test(groups)
    monkeypatch.setattr(runner, "_run_share", lambda share: ran.append(share.seeds) or real(share))
    resumed = exp.test(groups)
    assert ran == [[50_000], [50_001], [50_001]]
    for c in ("C1", "C3"):
        alone = evaluate_trials([lib.policy(k) for k in p1.values()], lib.task(c).reward_function(),
                                load_arena("Test_Arena_4"), 2, 100, seeds=[50_000, 50_001]).per_trial
        assert resumed[c].tolist() == alone


def test_a_policy_tested_on_several_rewards_runs_once_and_scores_as_alone(tmp_path, tiny, monkeypatch):
    """p1's skill alone on C1 and on C3, and the random policy on both: two robots per trial, not four, each
    scored as a separate evaluation on that task's reward scores it."""
    lib = Library(str(tmp_path / "kb.db"))
    exp = experiments.Experiment(lib, experiments.scale_named(tiny), "inline", 1)
    p1 = exp.train([exp.run(experiments.RunTag.primitive(tiny, "p1", True, 1, i), 1) for i in range(2)])
    skills = list(p1.values())
    groups = {(c, who): experiments.Group(c, skills if who == "p1" else [None, None])
              for c in ("C1", "C3") for who in ("p1", "random")}
    robots = []
    real = runner.score_trials
    monkeypatch.setattr(runner, "score_trials", lambda policies, *a: robots.append(len(policies)) or real(policies, *a))
    tested = exp.test(groups)
    assert robots == [4]
    for c in ("C1", "C3"):
        seeds = [experiments.EVAL_SEED + i for i in (0, 1)] * 2
        alone = evaluate_trials([lib.policy(k) for k in skills] + [RANDOM] * 2, lib.task(c).reward_function(),
                                load_arena("Test_Arena_4"), 2, 100, seeds=seeds).per_trial
        assert tested[(c, "p1")].tolist() == alone[:2] and tested[(c, "random")].tolist() == alone[2:]


def test_test_phase_policies_reach_workers_as_numpy(tmp_path, tiny, monkeypatch):
    """Torch tensors pickled to a worker each hold a file descriptor: a 60-trial test phase ran out of them."""
    lib = Library(str(tmp_path / "kb.db"))
    exp = experiments.Experiment(lib, experiments.scale_named(tiny), "process", 2)
    p1 = exp.train([exp.run(experiments.RunTag.primitive(tiny, "p1", True, 1, i), 1) for i in range(2)])
    sent, real = [], runner.parallel_map
    monkeypatch.setattr(runner, "parallel_map",
                        lambda fn, jobs, *a, **kw: sent.extend(jobs) or real(fn, jobs, *a, **kw))
    exp.test({("C1", "p1"): experiments.Group("C1", list(p1.values()))})
    actors = [p.actor for share in sent for p in share.policies]
    assert len(actors) == 2 and all(isinstance(v, np.ndarray) for a in actors for v in a.values())


@pytest.mark.slow
def test_the_fine_tuning_cost_runs_resumes_and_renders(tmp_path, tiny):
    lib = Library(str(tmp_path / "kb.db"))
    result = experiments.finetune_cost(lib, tiny, executor="inline", starts=("1", "arbitration"),
                                       fractions=(0.05, 0.5))
    rows = {r["task"]: r for r in result["rows"]}
    assert set(rows) == {"C1", "C2", "C3", "C4"} and result["fractions"] == [0.0, 0.05, 0.5]
    assert set(rows["C1"]["curves"]) == {"m1", "arbitration", "scratch"}
    assert all(len(curve) == 3 for curve in rows["C3"]["curves"].values())
    assert rows["C1"]["curves"]["scratch"][0] == 0.0
    skills = len(lib.report()[3].skills)
    again = experiments.finetune_cost(lib, tiny, executor="inline", starts=("1", "arbitration"),
                                      fractions=(0.05, 0.5))
    assert len(lib.report()[3].skills) == skills and again["rows"][0]["curves"] == result["rows"][0]["curves"]
    assert "| C1 | m1 |" in experiments.markdown(result) and "reaches 0.95 at" in experiments.markdown(result)
    assert all(p.exists() for p in experiments.figures(result, tmp_path))


def test_the_fine_tuning_cost_with_other_fine_tuning_settings(tmp_path, tiny):
    """Fine-tunings with other robots and learning rate (here the skills' own) are stored apart from the
    default's (FEW_ROBOTS), reuse the rest, record what they ran with, and say so in the table's caption."""
    from lifelong import FineTuning

    lib = Library(str(tmp_path / "kb.db"))
    few = experiments.finetune_cost(lib, tiny, executor="inline", starts=("1",), fractions=(0.5,))
    before = {s.id for t in lib.report() for s in t.skills}
    own = experiments.finetune_cost(lib, tiny, executor="inline", starts=("1",), fractions=(0.5,),
                                    settings=FineTuning())
    added = {s.id for t in lib.report() for s in t.skills} - before
    assert len(added) == 4 * 2  # one new fine-tuning per compound and trial; primitives, scratch, starts reused
    own_robots = experiments.SCALES[tiny].config.robots
    assert {lib.store.skill_info(k).hyperparameters["robots"] for k in added} == {own_robots}
    assert few["fine_tuning"] == {"robots": 4, "learning_rate": 0.005} and own["fine_tuning"]["robots"] is None
    assert "(fine-tuning with 4 robots, lr 0.005)" in experiments.markdown(few)
    assert "(fine-tuning with the skills' own settings)" in experiments.markdown(own)
    assert [p.name for p in experiments.figures(few, tmp_path)] == ["finetune_tiny.png"]
    assert [p.name for p in experiments.figures(own, tmp_path)] == ["finetune_tiny-own.png"]
