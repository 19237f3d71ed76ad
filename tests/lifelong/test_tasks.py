import numpy as np
import pytest
from lifelong.arenas import Readings

from lifelong.errors import InputError
from lifelong.representation import features_for, validate_features
from lifelong.tasks import builtin_tasks, conjunction, primitive, resolve_reward


def test_builtin_tasks_table_one():
    tasks = builtin_tasks()
    assert tasks["C4"].constituent_names == ("p1", "p2", "p3")
    assert tasks["C2"].features == ("gL", "gC", "gR", "c")  # Fig. 8


def test_and_identity_is_the_set_and_nested_ands_flatten():
    t = builtin_tasks()
    assert conjunction("x", [t["p3"], t["p1"]]).constituent_names == ("p1", "p3")
    assert conjunction("y", [t["C1"], t["p2"]]).constituent_names == ("p1", "p2", "p3")


def test_and_reward_is_the_mean():
    t = builtin_tasks()
    r = Readings(np.zeros((1, 12), np.int8), np.full((1, 8), 1000.0), np.full((1, 3), 100.0), np.ones(1, int),
                 np.ones(1, int), np.full(1, 0.004))
    parts = [t[p].reward_function()(r) for p in ("p1", "p2", "p3")]
    np.testing.assert_allclose(t["C4"].reward_function()(r), sum(parts) / 3)


def test_an_and_by_the_min_gives_no_partial_credit():
    """and_reward="min": the AND earns what its worst-done constituent earns, per robot and step."""
    t = builtin_tasks()
    rng = np.random.default_rng(0)
    r = Readings(rng.integers(0, 2, (6, 12)).astype(np.int8), rng.uniform(0, 4000, (6, 8)),
                 rng.uniform(0, 1000, (6, 3)), rng.integers(0, 3, 6), rng.integers(0, 3, 6), rng.uniform(0, 0.01, 6))
    parts = np.array([t[p].reward_function()(r) for p in ("p1", "p2", "p3")])
    by_min = conjunction("C4-min", [t["p1"], t["p2"], t["p3"]], and_reward="min")
    np.testing.assert_array_equal(by_min.reward_function()(r), parts.min(axis=0))
    assert (parts.min(axis=0) < parts.mean(axis=0)).any()  # the readings are ones where it differs
    with pytest.raises(InputError, match="and_reward must be mean"):
        conjunction("x", [t["p1"], t["p3"]], and_reward="product")


@pytest.mark.parametrize("bad", [[], ["pX"], ["pFR", "nope"]])
def test_bad_features(bad):
    with pytest.raises(InputError, match="feature"):
        validate_features(bad)


def test_and_of_one_or_of_itself_is_refused():
    p1 = builtin_tasks()["p1"]
    with pytest.raises(InputError, match="at least two"):
        conjunction("x", [p1])
    with pytest.raises(InputError, match="repeat"):
        conjunction("x", [p1, p1])


def nan_reward(readings):
    return np.full(len(readings.state), np.nan)


def text_reward(readings):
    return ["a"] * len(readings.state)


@pytest.mark.parametrize("fn,match", [(nan_reward, "NaN"), (text_reward, "number"), (42, "function")])
def test_bad_rewards_are_refused(fn, match):
    with pytest.raises(InputError, match=match):
        primitive("px", fn, ["c"], "Training_Arena_2")


def test_unregistered_reference_never_imports():
    with pytest.raises(InputError, match="not registered"):
        resolve_reward("os:system")


def test_representations():
    assert len(features_for(1, ("c",))) == 12
    assert features_for(2, ("gR", "gL")) == ("gL", "gR")
    with pytest.raises(InputError):
        features_for(3, ("c",))


def test_public_api_names_resolve():
    import lifelong

    assert sorted(lifelong.__all__) == sorted([*lifelong._EXPORTS, *lifelong._MODULES, "__version__"])
    for name in lifelong.__all__:
        assert getattr(lifelong, name) is not None


def test_reward_shape_corners():
    from lifelong.rewards import shaped

    f, x = np.array([1.0, 0.0, 0.0, 1.0, 0.5]), np.array([0.0, 0.0, 1.0, 1.0, 0.5])
    np.testing.assert_allclose(shaped(f, x), [0.25, 0.0, -0.25, -1.0, 0.5 * 0.25 * 0.5 - 0.5 * (0.25 + 0.375)])
