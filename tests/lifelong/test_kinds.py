"""The measured kind of a compound and the OR operators, on hand-built skills whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lifelong.agents.spec import NetworkSpec, categorical, gaussian
from lifelong.composition import Constituent, compose, operators_for
from lifelong.composition.value import _mlp, binary_states
from lifelong.errors import InputError
from lifelong.measure.compound_kinds import action_entropy, kind_of, measure_kind
from lifelong.measure.trials import Policy
from tests.lifelong.test_value_composition import constant_actor, critic_reading, net

FEATURES = ("pFR", "gL")
PAPER = {"type": "mlp-leakyrelu", "inputs": 2, "hidden": 1, "outputs": 3}


def discrete(out_weight, features=FEATURES, bias=(0.0, 1.0, 0.0)) -> Policy:
    """One hidden unit passing the sum of the inputs; logits = ``out_weight`` x that + ``bias``."""
    actor = {"0.weight": torch.ones(1, len(features)), "0.bias": torch.zeros(1),
             "2.weight": torch.tensor(out_weight, dtype=torch.float32)[:, None],
             "2.bias": torch.tensor(bias, dtype=torch.float32)}
    return Policy(actor, {**PAPER, "inputs": len(features)}, tuple(features))


LEFT, RIGHT = (3.0, 0.0, -3.0), (-3.0, 0.0, 3.0)
"""Where the hidden unit fires: left most wanted and right least (or the reverse)."""
ENGAGED = np.array([[1, 0], [0, 1], [1, 1]], dtype=np.float32)
"""States in which both constituents sense something."""


def test_two_identical_skills_are_complementary():
    a = discrete(LEFT)
    kind = measure_kind({"a": a, "b": a}, ENGAGED, FEATURES)
    assert kind.kind == "complementary" and kind.agree == 1.0 and kind.opposed == 0.0


def test_two_skills_with_opposite_preferences_are_contradictory():
    kind = measure_kind({"a": discrete(LEFT), "b": discrete(RIGHT)}, ENGAGED, FEATURES)
    assert kind.kind == "contradictory" and kind.opposed == 1.0
    assert kind.pairs[0].a == "a" and kind.pairs[0].b == "b"


def test_a_skill_whose_features_never_vary_is_indifferent():
    # a reads pFR only, which stays off over the visited states: it cannot respond to anything there
    a, b = discrete(LEFT, ("pFR",)), discrete(RIGHT, ("gL",))
    kind = measure_kind({"a": a, "b": b}, np.array([[0, 0], [0, 1]], dtype=np.float32), FEATURES)
    assert kind.kind == "disjoint" and kind.indifferent == 1.0


def test_wanting_different_but_not_opposite_actions_is_disjoint():
    # where pFR is on, a wants left (least right) and b forward (least right): different, not opposite; where it
    # is off both want forward. Half and half: a tie, which goes to disjoint
    a = discrete(LEFT, ("pFR",))
    b = discrete((0.0, 0.0, 0.0), ("gL",), bias=(0.5, 3.0, 0.0))
    kind = measure_kind({"a": a, "b": b}, np.array([[1, 0], [0, 1]], dtype=np.float32), FEATURES)
    assert kind.other == 0.5 and kind.agree == 0.5 and kind.kind == "disjoint"


def test_a_near_uniform_policy_is_indifferent():
    flat = discrete((0.0, 0.0, 0.0), bias=(0.0, 0.0, 0.0))
    kind = measure_kind({"a": discrete(LEFT), "b": flat}, ENGAGED, FEATURES)
    assert kind.indifferent == 1.0 and kind.kind == "disjoint"


def test_visits_weigh_the_shares():
    a, b = discrete(LEFT, ("pFR",)), discrete(RIGHT)
    states = np.array([[1, 0], [0, 0]], dtype=np.float32)  # opposed where pFR is on, both forward elsewhere
    kind = measure_kind({"a": a, "b": b}, states, FEATURES, weights=np.array([3, 1]))
    assert kind.opposed == 0.75 and kind.agree == 0.25


def test_three_constituents_average_their_pairs():
    kind = measure_kind({"a": discrete(LEFT), "b": discrete(LEFT), "c": discrete(RIGHT)}, ENGAGED, FEATURES)
    assert len(kind.pairs) == 3
    assert [p.kind for p in kind.pairs] == ["complementary", "contradictory", "contradictory"]
    assert kind.kind == "contradictory" and kind.opposed == pytest.approx(2 / 3)


def test_ties_go_to_disjoint():
    assert kind_of(0.4, 0.4, 0.2) == "complementary"
    assert kind_of(0.3, 0.3, 0.3) == "disjoint"
    assert kind_of(0.2, 0.5, 0.3) == "contradictory"


def gaussian_policy(mean) -> Policy:
    spec = NetworkSpec(2, (1,), gaussian(2, (-1, -1), (1, 1)))
    actor = {k: torch.zeros_like(v) for k, v in spec.module().state_dict().items()}
    actor["2.bias"] = torch.tensor(mean, dtype=torch.float32)
    return Policy(actor, spec.to_dict(), ("l00", "l01"))


def test_continuous_actions_compare_the_directions_of_their_means():
    states = np.array([[0.5, 0.5], [0.2, 0.9]], dtype=np.float32)
    features = ("l00", "l01")
    same = measure_kind({"a": gaussian_policy((0.5, 0.2)), "b": gaussian_policy((0.6, 0.3))}, states, features)
    opposite = measure_kind({"a": gaussian_policy((0.5, 0.2)), "b": gaussian_policy((-0.5, -0.1))}, states,
                            features)
    apart = measure_kind({"a": gaussian_policy((0.5, 0.0)), "b": gaussian_policy((0.0, 0.5))}, states, features)
    assert same.kind == "complementary" and opposite.kind == "contradictory"
    assert apart.other == 1.0 and apart.kind == "disjoint"  # at right angles: neither the same nor opposite


def test_action_entropy_is_one_for_a_uniform_policy():
    flat = discrete((0.0, 0.0, 0.0), bias=(0.0, 0.0, 0.0))
    assert action_entropy(flat, ENGAGED, FEATURES) == pytest.approx(1.0)
    assert action_entropy(discrete(LEFT), ENGAGED, FEATURES) < 0.5
    assert action_entropy(gaussian_policy((0.5, 0.2)), ENGAGED, ("l00", "l01")) is None


# --- OR operators ------------------------------------------------------------------------------------------


def chosen(composed) -> dict[tuple[int, int], int]:
    states = binary_states(2)
    return {tuple(int(v) for v in s): int(a) for s, a in zip(states, _mlp(composed.actor, states).argmax(1))}


A = Constituent(constant_actor([5.0, 4.0, -20.0]), critic_reading(0), FEATURES)
B = Constituent(constant_actor([-20.0, 4.0, 5.0]), critic_reading(1), FEATURES)


def test_or_max_never_takes_the_compromise_and_min_takes():
    # equal values: Q_i differs by beta log pi_i only; the AND takes action 1 (neither forbids it), the OR the
    # action one constituent wants most (0 or 2), never the compromise
    a, b = A._replace(critic=critic_reading(0)), B._replace(critic=critic_reading(0))
    assert set(chosen(compose("and-min", [a, b])).values()) == {1}
    assert 1 not in set(chosen(compose("or-max", [a, b], kind="or")).values())


def test_or_max_follows_the_satisfied_constituent():
    # in (0, 1) B is satisfied (V_B = 1) and A not: the OR is satisfied by doing what B does, and the reverse
    out = chosen(compose("or-max", [A, B], kind="or"))
    assert out[(0, 1)] == 2 and out[(1, 0)] == 0


def test_or_arbitration_hands_the_action_to_the_best_placed():
    # the AND's arbitration gives the action to the constituent in trouble; the OR's to the one best placed
    for method in ("arbitration", "arbitration-hard"):
        and_, or_ = chosen(compose(method, [A, B])), chosen(compose(method, [A, B], kind="or"))
        assert and_[(0, 1)] == 0 and and_[(1, 0)] == 2
        assert or_[(0, 1)] == 2 and or_[(1, 0)] == 0


def test_an_or_is_valued_above_the_and_where_one_constituent_is_satisfied():
    # the OR's value target is max(V_A, V_B) = (0, 1, 1, 1), the AND's their mean (0, 0.5, 0.5, 1); the distilled
    # critic (one hidden layer, fitted for 400 steps) lies between, and above the AND's where one is satisfied
    states = binary_states(2)
    or_ = _mlp(compose("or-max", [A, B], kind="or").critic, states)[:, 0]
    and_ = _mlp(compose("and-min", [A, B]).critic, states)[:, 0]
    assert (or_[1:3] > and_[1:3] + 0.2).all()


def test_parameter_averaging_composes_an_or_as_it_does_an_and():
    a = Constituent(net([[1.0, 0.0]], [0.0], [[1.0]] * 3, [0.0] * 3), critic_reading(0), FEATURES)
    b = Constituent(net([[0.0, 1.0]], [0.0], [[2.0]] * 3, [1.0] * 3), critic_reading(1), FEATURES)
    for method in ("1", "ensemble"):
        and_, or_ = compose(method, [a, b]), compose(method, [a, b], kind="or")
        assert all(torch.equal(and_.actor[k], or_.actor[k]) for k in and_.actor)


def test_operators_with_no_meaning_for_a_kind_refuse_it_with_the_reason():
    with pytest.raises(InputError, match="does not compose an OR: .*use --method or-max"):
        compose("and-min", [A, B], kind="or")
    with pytest.raises(InputError, match="does not compose an AND: .*use --method and-min"):
        compose("or-max", [A, B])
    assert "or-max" not in {op.name for op in operators_for("and")}
    assert "and-min" not in {op.name for op in operators_for("or")}


def test_the_hand_built_actor_is_the_paper_architecture():
    assert NetworkSpec.from_dict(PAPER, "categorical").head == categorical(3)
