"""The hand-written A2C step against torch autograd, clip_grad_norm_ and torch's optimizers."""

import copy

import numpy as np
import pytest
import torch
from lifelong.arenas import FEATURES
from torch import nn

from lifelong.agents.networks import initial_networks
from lifelong.agents.update import FlatParameters, Optimizer, a2c_gradients

ENTROPY, VALUE, CLIP = 0.03, 0.5, 0.5


def torch_step(actor, critic, optimizer, x, actions, returns):
    """The A2C update as autograd computes it (the trainer's implementation before update.py)."""
    x, actions, returns = torch.from_numpy(x), torch.from_numpy(actions), torch.from_numpy(returns)
    values = critic(x).squeeze(1)
    value_loss = VALUE * (returns - values).pow(2).mean()
    advantages = returns - values.detach()
    log_probs = torch.log_softmax(actor(x), dim=1)
    policy_loss = -(log_probs.gather(1, actions[:, None]).squeeze(1) * advantages).mean()
    entropy_loss = (log_probs.exp() * log_probs).sum(dim=1).mean()
    optimizer.zero_grad()
    (policy_loss + ENTROPY * entropy_loss + value_loss).backward()
    nn.utils.clip_grad_norm_(actor.parameters(), CLIP)
    nn.utils.clip_grad_norm_(critic.parameters(), CLIP)
    optimizer.step()
    return policy_loss.item(), entropy_loss.item(), value_loss.item()


@pytest.mark.parametrize("kind", ["adam", "rmsprop"])
@pytest.mark.parametrize("scale", [0.1, 30.0], ids=["unclipped", "clipped"])
def test_matches_torch(kind, scale):
    rng = np.random.default_rng(0)
    actor, critic = initial_networks(FEATURES, 32, seed=1)
    ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    params = FlatParameters(actor, critic)
    ours = Optimizer(kind, params, 0.01, CLIP)
    torch_opt = {"adam": torch.optim.Adam, "rmsprop": torch.optim.RMSprop}[kind]
    theirs = torch_opt([*ref_actor.parameters(), *ref_critic.parameters()], lr=0.01)
    for _ in range(5):
        x = rng.random((256, len(FEATURES)), dtype=np.float32)
        with torch.no_grad():
            values_before = ref_critic(torch.from_numpy(x))[:, 0].numpy().astype(np.float64)
        actions = rng.integers(0, 3, 256)
        returns = (scale * rng.standard_normal(256)).astype(np.float32)
        losses = a2c_gradients(params, x, actions, returns, ENTROPY, VALUE)
        ours.step()
        expected = torch_step(ref_actor, ref_critic, theirs, x, actions, returns)
        np.testing.assert_allclose(losses[:3], expected, rtol=1e-4, atol=1e-6)
        ev = 1 - np.var(returns - values_before) / np.var(returns)
        assert losses.explained_variance == pytest.approx(ev, rel=1e-3, abs=1e-4)
    for mine, ref in ((actor, ref_actor), (critic, ref_critic)):
        for (name, p), q in zip(mine.named_parameters(), ref.parameters()):
            np.testing.assert_allclose(p.detach().numpy(), q.detach().numpy(), atol=2e-5, err_msg=name)


def test_torch_parameters_are_views_of_the_buffer():
    actor, critic = initial_networks(FEATURES[:3], 8, seed=0)
    before = actor.state_dict()["0.weight"].clone()
    params = FlatParameters(actor, critic)
    assert torch.equal(actor.state_dict()["0.weight"], before)
    params.data[:] = 0
    assert not actor[0].weight.detach().numpy().any() and not critic[2].bias.item()
