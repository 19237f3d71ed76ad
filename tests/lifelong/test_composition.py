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


def test_bad_composition_input():
    a = Constituent(net(1.0), net(1.0), ("pFR", "c"))
    with pytest.raises(InputError, match="representation 1"):
        method_1([a, Constituent(net(1.0, 1), net(1.0, 1), ("c",))])
    with pytest.raises(InputError, match="architectures"):
        method_1([a, Constituent({**net(1.0), "0.bias": torch.zeros(4)}, net(1.0), ("pFR", "c"))])
    with pytest.raises(InputError, match="coefficients"):
        method_1([a, a], [1.0])
    with pytest.raises(InputError, match="unknown composition method"):
        compose("7", [a, a])
    with pytest.raises(InputError, match="at least two"):
        method_1([a])
