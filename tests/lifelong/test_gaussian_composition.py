"""Every composition operator on skills with a Gaussian head: a known answer from hand-built networks, or a
refusal that says why."""

from __future__ import annotations

import math

import pytest
import torch

from lifelong.agents.spec import LOG_STD, NetworkSpec, categorical, gaussian, value
from lifelong.composition import Constituent, compose
from lifelong.errors import InputError

FEATURES = ("l00", "l01")


def _skill(mean: tuple[float, float], log_std: tuple[float, float], slope: float = 0.0) -> Constituent:
    """A network whose action mean is ``mean`` plus ``slope`` x its first feature, with the given log-std."""
    actor = NetworkSpec(2, (4,), gaussian(2, (-1, -1), (1, 1))).module().state_dict()
    critic = NetworkSpec(2, (4,), value()).module().state_dict()
    for state in (actor, critic):
        for key in state:
            state[key] = torch.zeros_like(state[key])
    actor["0.weight"][0, 0] = 1.0  # hidden unit 0 passes the first feature (inputs are >= 0: LeakyReLU is identity)
    actor["2.weight"][:, 0] = slope
    actor["2.bias"] = torch.tensor(mean)
    actor[LOG_STD] = torch.tensor(log_std)
    init = ({k: torch.zeros_like(v) for k, v in actor.items()}, {k: torch.zeros_like(v) for k, v in critic.items()})
    return Constituent(actor, critic, FEATURES, init, learner="ppo")


def _mean(state: dict, x: tuple[float, float]) -> torch.Tensor:
    spec = NetworkSpec.of_state(state, NetworkSpec(2, (4,), gaussian(2, (-1, -1), (1, 1))))
    return spec.torch_forward(state, torch.tensor([x]))[0]


A, B = _skill((0.4, -0.2), (0.0, math.log(0.5)), slope=1.0), _skill((-0.2, 0.6), (math.log(0.5), 0.0))


@pytest.mark.parametrize("method", ["1", "2"])
def test_parameter_averaging_averages_the_log_std_too(method):
    composed = compose(method, [A, B])
    assert torch.allclose(composed.actor[LOG_STD], (A.actor[LOG_STD] + B.actor[LOG_STD]) / 2)
    assert torch.allclose(_mean(composed.actor, (0.5, 0.0)), torch.tensor([0.1 + 0.25, 0.2 + 0.25]))


def test_task_arithmetic_moves_the_log_std_from_the_initial_network():
    composed = compose("task-arithmetic", [A, B], [0.5, 0.5])
    assert torch.allclose(composed.actor[LOG_STD], 0.5 * A.actor[LOG_STD] + 0.5 * B.actor[LOG_STD])


def test_ensemble_means_the_means():
    composed = compose("ensemble", [A, B])
    assert torch.allclose(_mean(composed.actor, (0.5, 0.0)), torch.tensor([(0.9 - 0.2) / 2, (0.3 + 0.6) / 2]))
    assert torch.allclose(composed.actor[LOG_STD], (A.actor[LOG_STD] + B.actor[LOG_STD]) / 2)


def test_product_of_gaussian_experts_is_the_precision_weighted_mean():
    composed = compose("product-of-experts", [A, B], [1.0, 1.0])
    # dimension 0: sigma 1 and 0.5, precisions 1 and 4; dimension 1: 4 and 1
    x = (0.5, 0.0)
    mean_a, mean_b = torch.tensor([0.9, 0.3]), torch.tensor([-0.2, 0.6])
    expected = torch.tensor([(1 * mean_a[0] + 4 * mean_b[0]) / 5, (4 * mean_a[1] + 1 * mean_b[1]) / 5])
    assert torch.allclose(_mean(composed.actor, x), expected, atol=1e-6)
    assert torch.allclose(composed.actor[LOG_STD], torch.full((2,), -0.5 * math.log(5.0)), atol=1e-6)
    weighted = compose("product-of-experts", [A, B], [2.0, 1.0])  # a confident expert's precision counts double
    assert torch.allclose(_mean(weighted.actor, x)[0], (2 * mean_a[0] + 4 * mean_b[0]) / 6, atol=1e-6)


@pytest.mark.parametrize("method", ["arbitration", "arbitration-hard", "and-min", "weight-matching"])
def test_operators_that_cannot_compose_gaussian_skills_say_why(method):
    with pytest.raises(InputError, match=f"method {method} does not compose skills with continuous actions: "):
        compose(method, [A, B], [1.0, 1.0])


def test_a_discrete_and_a_continuous_skill_are_refused():
    discrete_actor = NetworkSpec(2, (4,), categorical(3)).module().state_dict()
    other = Constituent(discrete_actor, B.critic, FEATURES, B.init)
    with pytest.raises(InputError, match="skill of discrete actions with one of continuous actions"):
        compose("1", [A, other])
