"""The operators that use the critics, and weight matching, on hand-built networks whose answer is known."""

import math

import pytest
import torch

from lifelong.composition import Constituent, compose
from lifelong.composition.value import _mlp, binary_states, match_hidden_units, product_of_experts
from lifelong.errors import InputError

FEATURES = ("pFR", "gL")


def net(hidden_weight, hidden_bias, output_weight, output_bias) -> dict:
    return {"0.weight": torch.tensor(hidden_weight, dtype=torch.float32),
            "0.bias": torch.tensor(hidden_bias, dtype=torch.float32),
            "2.weight": torch.tensor(output_weight, dtype=torch.float32),
            "2.bias": torch.tensor(output_bias, dtype=torch.float32)}


def constant_actor(logits) -> dict:
    return net([[0.0, 0.0]], [0.0], [[0.0]] * 3, logits)


def critic_reading(column: int, scale: float = 1.0) -> dict:
    """V(s) = scale * s[column] (one ReLU-like unit, inputs are 0/1)."""
    w = [[0.0, 0.0]]
    w[0][column] = 1.0
    return net(w, [0.0], [[scale]], [0.0])


def actions(composed) -> dict[tuple[int, int], int]:
    states = binary_states(2)
    best = _mlp(composed.actor, states).argmax(1)
    return {tuple(int(v) for v in s): int(a) for s, a in zip(states, best)}


def test_binary_states_enumerate_every_state():
    assert binary_states(2).tolist() == [[0, 0], [0, 1], [1, 0], [1, 1]]
    assert binary_states(20).shape == (65_536, 20)


def test_hard_arbitration_hands_the_action_to_the_constituent_in_trouble():
    # A wants action 0 and is fine when pFR is on; B wants action 2 and is fine when gL is on.
    a = Constituent(constant_actor([3.0, 0.0, 0.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([0.0, 0.0, 3.0]), critic_reading(1), FEATURES)
    out = compose("arbitration-hard", [a, b])
    chosen = actions(out)
    assert chosen[(0, 1)] == 0  # A is in trouble (pFR off), B is fine
    assert chosen[(1, 0)] == 2
    assert out.fidelity == 1.0


def test_soft_arbitration_leans_to_the_one_in_trouble():
    a = Constituent(constant_actor([3.0, 0.0, 0.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([0.0, 0.0, 3.0]), critic_reading(1), FEATURES)
    chosen = actions(compose("arbitration", [a, b]))
    assert chosen[(0, 1)] == 0 and chosen[(1, 0)] == 2


def test_and_min_takes_the_action_no_constituent_forbids():
    # equal values: each Q_i differs by beta log pi_i only, and action 1 is the only one neither forbids
    a = Constituent(constant_actor([5.0, 4.0, -20.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([-20.0, 4.0, 5.0]), critic_reading(0), FEATURES)
    assert set(actions(compose("and-min", [a, b])).values()) == {1}


def test_and_min_lets_the_satisfied_constituent_give_way():
    # in (0, 1) A is failing (V_A = 0) and B satisfied (V_B = 1): A's preferred action 0 wins the min
    a = Constituent(constant_actor([5.0, 4.0, -20.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([-20.0, 4.0, 5.0]), critic_reading(1), FEATURES)
    chosen = actions(compose("and-min", [a, b]))
    assert chosen[(0, 1)] == 0 and chosen[(1, 0)] == 2


def test_product_of_experts_is_the_weighted_sum_of_logits_exactly():
    a = Constituent(constant_actor([1.0, 0.0, 0.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([0.0, 2.0, 0.0]), critic_reading(1), FEATURES)
    out = product_of_experts([a, b], [0.5, 2.0])
    logits = _mlp(out.actor, binary_states(2))
    torch.testing.assert_close(logits, torch.tensor([[0.5, 4.0, 0.0]] * 4))
    with pytest.raises(InputError, match="inverse temperature"):
        product_of_experts([a, b])


def test_critics_on_different_scales_are_refused():
    a = Constituent(constant_actor([1.0, 0.0, 0.0]), critic_reading(0), FEATURES)
    b = Constituent(constant_actor([0.0, 1.0, 0.0]), critic_reading(1, scale=100.0), FEATURES)
    for method in ("arbitration", "arbitration-hard", "and-min"):
        with pytest.raises(InputError, match="different scales"):
            compose(method, [a, b])


def test_weight_matching_undoes_a_permutation():
    torch.manual_seed(0)
    actor = {"0.weight": torch.randn(6, 2), "0.bias": torch.randn(6), "2.weight": torch.randn(3, 6),
             "2.bias": torch.randn(3)}
    critic = {"0.weight": torch.randn(6, 2), "0.bias": torch.randn(6), "2.weight": torch.randn(1, 6),
              "2.bias": torch.randn(1)}
    order = torch.tensor([3, 0, 5, 1, 4, 2])

    def permuted(s):
        return {"0.weight": s["0.weight"][order], "0.bias": s["0.bias"][order], "2.weight": s["2.weight"][:, order],
                "2.bias": s["2.bias"]}

    a = Constituent(actor, critic, FEATURES)
    b = Constituent(permuted(actor), permuted(critic), FEATURES)
    matched = match_hidden_units(a, b)
    for key in actor:
        torch.testing.assert_close(matched.actor[key], actor[key])
    plain, aligned = compose("1", [a, b]), compose("weight-matching", [a, b])
    torch.testing.assert_close(aligned.actor["0.weight"], actor["0.weight"])  # the average of a net with itself
    assert not torch.allclose(plain.actor["0.weight"], actor["0.weight"])


@pytest.mark.parametrize("weights", [[math.nan, 1.0], [math.inf, 1.0], [-1.0, 1.0], [0.0, 0.0]])
def test_bad_coefficients_are_refused(weights):
    a = Constituent(constant_actor([1.0, 0.0, 0.0]), critic_reading(0), FEATURES)
    for method in ("1", "2", "ensemble", "arbitration", "product-of-experts"):
        with pytest.raises(InputError, match="coefficients"):
            compose(method, [a, a], weights)


def test_task_arithmetic_takes_negative_coefficients():
    init = (constant_actor([0.0, 0.0, 0.0]), critic_reading(0))
    a = Constituent(constant_actor([1.0, 0.0, 0.0]), critic_reading(0), FEATURES, init)
    b = Constituent(constant_actor([0.0, 1.0, 0.0]), critic_reading(0), FEATURES, init)
    out = compose("task-arithmetic", [a, b], [1.0, -1.0])
    torch.testing.assert_close(out.actor["2.bias"], torch.tensor([1.0, -1.0, 0.0]))
    with pytest.raises(InputError, match="finite"):
        compose("task-arithmetic", [a, b], [math.nan, 1.0])
