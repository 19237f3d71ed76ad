import numpy as np
import pytest
import torch

from lifelong.composition import Constituent, compose, method_1, method_2, widen
from lifelong.errors import InputError


def net(value: float, inputs: int = 2) -> dict:
    return {"0.weight": torch.full((3, inputs), value), "0.bias": torch.full((3,), value),
            "2.weight": torch.full((1, 3), value), "2.bias": torch.full((1,), value)}


def test_method_1_averages_actor_and_critic_separately():
    a = Constituent(net(1.0), net(10.0), ("pFR", "c"))
    b = Constituent(net(3.0), net(30.0), ("pFR", "c"))
    out = method_1([a, b])
    assert torch.equal(out.actor["0.weight"], torch.full((3, 2), 2.0))
    assert torch.equal(out.critic["2.bias"], torch.full((1,), 20.0))
    weighted = method_1([a, b], [0.75, 0.25])
    assert torch.allclose(weighted.actor["0.bias"], torch.full((3,), 1.5))


def test_method_2_aligns_columns_by_feature_name():
    a = Constituent(net(1.0, 1), net(1.0, 1), ("c",))
    b = Constituent(net(3.0, 2), net(3.0, 2), ("gL", "gR"))
    out = method_2([a, b])
    assert out.features == ("gL", "gR", "c")
    # each column comes from one constituent, halved by the average with the other's zeros
    assert torch.equal(out.actor["0.weight"][:, 2], torch.full((3,), 0.5))
    assert torch.equal(out.actor["0.weight"][:, 0], torch.full((3,), 1.5))
    assert torch.equal(out.actor["0.bias"], torch.full((3,), 2.0))


def test_widen_places_columns():
    w = widen({"0.weight": torch.tensor([[1.0, 2.0]])}, ("gR", "pFR"), ("pFR", "gL", "gR"))
    assert torch.equal(w["0.weight"], torch.tensor([[2.0, 0.0, 1.0]]))


def test_method_1_lines_up_different_vectors_by_name():
    a = Constituent(net(1.0), net(1.0), ("pFR", "c"))
    out = method_1([a, Constituent(net(3.0, 1), net(3.0, 1), ("c",))])
    assert out.features == ("pFR", "c")
    assert torch.equal(out.actor["0.weight"][:, 0], torch.full((3,), 0.5))  # pFR: (1 + 0) / 2
    assert torch.equal(out.actor["0.weight"][:, 1], torch.full((3,), 2.0))  # c: (1 + 3) / 2


def test_bad_composition_input():
    a = Constituent(net(1.0), net(1.0), ("pFR", "c"))
    with pytest.raises(InputError, match="architectures"):
        method_1([a, Constituent({**net(1.0), "0.bias": torch.zeros(4)}, net(1.0), ("pFR", "c"))])
    with pytest.raises(InputError, match="coefficients"):
        method_1([a, a], [1.0])
    with pytest.raises(InputError, match="unknown composition method"):
        compose("7", [a, a])
    with pytest.raises(InputError, match="at least two"):
        method_1([a])


def test_task_arithmetic_adds_task_vectors_to_the_shared_init():
    init = (net(1.0), net(1.0))
    a = Constituent(net(2.0), net(1.0), ("pFR", "c"), init)
    b = Constituent(net(4.0), net(1.0), ("pFR", "c"), init)
    out = compose("task-arithmetic", [a, b])
    assert torch.equal(out.actor["0.weight"], torch.full((3, 2), 1.0 + 1.0 + 3.0))
    half = compose("task-arithmetic", [a, b], [0.5, 0.5])
    assert torch.equal(half.actor["0.bias"], method_1([a, b]).actor["0.bias"])  # λ = 1/n is the average
    with pytest.raises(InputError, match="shared initialization"):
        compose("task-arithmetic", [a, Constituent(net(4.0), net(1.0), ("pFR", "c"), (net(0.0), net(0.0)))])
    with pytest.raises(InputError, match="initial network"):
        compose("task-arithmetic", [a, Constituent(net(4.0), net(1.0), ("pFR", "c"))])


def test_ensemble_network_outputs_the_mean_of_the_constituents():
    from lifelong.agents.networks import make_network

    torch.manual_seed(0)
    nets = [make_network(2, 4, 3), make_network(1, 4, 3)]
    parts = [Constituent(nets[0].state_dict(), nets[0].state_dict(), ("pFR", "c")),
             Constituent(nets[1].state_dict(), nets[1].state_dict(), ("c",))]
    out = compose("ensemble", parts)
    wide = make_network(2, 8, 3)
    wide.load_state_dict(out.actor)
    x = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    expected = (nets[0](x) + nets[1](x[:, 1:])) / 2
    assert torch.allclose(wide(x), expected, atol=1e-6)


def test_the_operator_registry_holds_each_operators_facts():
    from lifelong.composition import OPERATORS, Operator, operator, register_operator
    from lifelong.representation import FULL, TASK_SPECIFIC

    assert list(OPERATORS) == ["1", "2", "task-arithmetic", "ensemble", "arbitration", "arbitration-hard", "and-min",
                               "or-max", "product-of-experts", "weight-matching"]
    assert operator("and-min").compounds == ("and",) and operator("or-max").compounds == ("or",)
    assert operator("arbitration").or_function is not None and operator("1").or_function is None
    assert [op.label for op in OPERATORS.values()][:4] == ["m1", "m2", "task-arithmetic", "ensemble"]
    assert operator("product-of-experts").calibrated and operator("arbitration").check is not None
    assert operator("2").representation == TASK_SPECIFIC and operator("ensemble").representation == FULL
    assert operator("1").shared_init and operator("task-arithmetic").initial_networks
    assert not operator("ensemble").same_architecture
    with pytest.raises(InputError, match="already registered"):
        register_operator(Operator("1", "m1", method_1, FULL, "again"))


def test_a_registered_operator_composes_through_compose():
    from lifelong.composition import OPERATORS, Composed, Operator, register_operator
    from lifelong.representation import FULL

    def first(parts, coefficients=None):
        return Composed(parts[0].actor, parts[0].critic, parts[0].features, (1.0, 0.0))

    register_operator(Operator("first", "first", first, FULL, "the first constituent"))
    try:
        a, b = Constituent(net(1.0), net(1.0), ("c",)), Constituent(net(2.0), net(2.0), ("c",))
        assert torch.equal(compose("first", [a, b]).actor["0.bias"], torch.full((3,), 1.0))
    finally:
        del OPERATORS["first"]


def test_requirements_are_checked_before_composing():
    a = Constituent(net(1.0), net(1.0), ("pFR", "c"))
    wide = {"0.weight": torch.ones(5, 2), "0.bias": torch.ones(5), "2.weight": torch.ones(1, 5),
            "2.bias": torch.ones(1)}
    with pytest.raises(InputError, match="one network shape"):
        compose("1", [a, Constituent(wide, wide, ("pFR", "c"))])
    assert compose("ensemble", [a, Constituent(wide, wide, ("pFR", "c"))]).actor["0.bias"].shape == (8,)
    with pytest.raises(InputError, match="no stored critic"):
        compose("1", [a, Constituent(net(1.0), {}, ("pFR", "c"))])


def test_task_arithmetic_lines_up_vectors_and_an_unread_feature_moves_nothing():
    from lifelong.agents.networks import initial_networks
    from lifelong.composition import task_arithmetic

    def skill(features, shift):
        actor, critic = (n.state_dict() for n in initial_networks(features, 4, seed=7))
        moved = {k: v + shift for k, v in actor.items()}
        return Constituent(moved, {k: v + shift for k, v in critic.items()}, features, (actor, critic))

    a, b = skill(("pFR",), 1.0), skill(("pFR", "lF"), 2.0)
    out = task_arithmetic([a, b])
    base, _ = (n.state_dict() for n in initial_networks(("pFR", "lF"), 4, seed=7))
    assert out.features == ("pFR", "lF")
    torch.testing.assert_close(out.actor["0.weight"][:, 0], base["0.weight"][:, 0] + 3.0)  # both moved pFR
    torch.testing.assert_close(out.actor["0.weight"][:, 1], base["0.weight"][:, 1] + 2.0)  # only b reads lF


def test_compose_many_in_worker_processes_stores_what_one_at_a_time_would(tmp_path):
    """The distilled operators run in a process pool after the coordinator's own checks ran torch on every
    binary state: the workers must neither hang nor compose anything different."""
    from lifelong import Budget, Library
    from lifelong.rooms.training import ComposeRun

    lib = Library(str(tmp_path / "kb.db"))
    p1, p3 = lib.train_many(["p1", "p3"], Budget(1, 500), executor="inline")
    runs = [ComposeRun("C1", (p1, p3), method) for method in ("arbitration", "and-min", "1")]
    parallel = lib.compose_many(runs, "process", 2)
    inline = lib.compose_many(runs, "inline")
    for a, b in zip(parallel, inline):
        pa, pb = lib.policy(a), lib.policy(b)
        assert all(torch.equal(pa.actor[k], pb.actor[k]) for k in pa.actor)


def test_a_distilled_composition_stores_its_fidelity_and_a_bundle_keeps_it(tmp_path):
    from lifelong import Budget, Library

    lib = Library(str(tmp_path / "kb.db"))
    lib.train_many(["p1", "p3"], Budget(1, 500), executor="inline")
    distilled, averaged = lib.compose("C1", "arbitration"), lib.compose("C1", "1")
    fidelity = lib.skill_info(distilled).fidelity
    assert fidelity is not None and 0.5 < fidelity <= 1.0  # a share of states, most of them kept
    assert lib.skill_info(averaged).fidelity is None  # an average is the skill itself, nothing to keep
    lib.export_skills([distilled], tmp_path / "b.zip")
    other = Library(str(tmp_path / "other.db"))
    imported = other.import_skills(tmp_path / "b.zip")
    assert other.skill_info(imported.skills[distilled]).fidelity == fidelity


@pytest.mark.parametrize("hidden", [(8,), (8, 6), (5, 4, 3)])
def test_the_ensemble_is_the_mean_of_the_outputs_at_any_depth(hidden):
    from lifelong.agents.networks import initial_networks
    from lifelong.agents.spec import NetworkSpec, categorical

    features = ("pFR", "pFL", "gL")
    nets = [initial_networks(features, hidden, seed) for seed in (0, 1)]
    parts = [Constituent(a.state_dict(), c.state_dict(), features) for a, c in nets]
    composed = compose("ensemble", parts)
    x = np.random.default_rng(0).random((50, 3), dtype=np.float32)
    wide = NetworkSpec.of_state(composed.actor, NetworkSpec(3, hidden, categorical(3)))
    assert wide.hidden == tuple(2 * h for h in hidden)
    expected = np.mean([a.spec.forward(a.state_dict(), x) for a, _ in nets], axis=0)
    np.testing.assert_allclose(wide.forward(composed.actor, x), expected, rtol=1e-5, atol=1e-6)
