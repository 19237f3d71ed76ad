"""The hand-written A2C step against torch autograd (``update.reference_a2c_loss``, the executable
specification of the loss), clip_grad_norm_ and torch's optimizers: for both heads, for 1, 2 and 3 hidden
layers, and for both activations."""

import copy
import math

import numpy as np
import pytest
import torch
from lifelong.arenas import FEATURES
from torch import nn

from lifelong.agents.networks import initial_networks
from lifelong.agents.spec import NetworkSpec, categorical, gaussian
from lifelong.agents.update import FlatParameters, Optimizer, a2c_gradients, reference_a2c_loss
from lifelong.errors import InputError

ENTROPY, VALUE, CLIP = 0.03, 0.5, 0.5
HEADS = {"categorical": categorical(3), "gaussian": gaussian(2, [-1.0, -2.0], [1.0, 2.0], log_std_init=-0.5)}


def reference_step(loss, actor, critic, optimizer):
    """One update as autograd computes it: the reference loss, per-network clipping, the optimizer."""
    total, losses = loss
    optimizer.zero_grad()
    total.backward()
    nn.utils.clip_grad_norm_(actor.parameters(), CLIP)
    nn.utils.clip_grad_norm_(critic.parameters(), CLIP)
    optimizer.step()
    return losses


def torch_step(actor, critic, optimizer, x, actions, returns):
    loss = reference_a2c_loss(actor, critic, torch.from_numpy(x), torch.from_numpy(actions),
                              torch.from_numpy(returns), ENTROPY, VALUE)
    return reference_step(loss, actor, critic, optimizer)


def batch_actions(head, rng, n):
    if head.kind == "gaussian":
        return rng.standard_normal((n, head.size)).astype(np.float32)
    return rng.integers(0, head.size, n)


@pytest.mark.parametrize("kind", ["adam", "rmsprop"])
@pytest.mark.parametrize("scale", [0.1, 30.0], ids=["unclipped", "clipped"])
@pytest.mark.parametrize("hidden", [(32,), (16, 12), (8, 8, 8)], ids=["1-layer", "2-layers", "3-layers"])
@pytest.mark.parametrize("head", list(HEADS))
def test_matches_torch(kind, scale, hidden, head):
    rng = np.random.default_rng(0)
    actor, critic = initial_networks(FEATURES, hidden, seed=1, head=HEADS[head])
    ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    params = FlatParameters(actor, critic)
    ours = Optimizer(kind, params, 0.01, CLIP)
    torch_opt = {"adam": torch.optim.Adam, "rmsprop": torch.optim.RMSprop}[kind]
    theirs = torch_opt([*ref_actor.parameters(), *ref_critic.parameters()], lr=0.01)
    for _ in range(5):
        x = rng.random((256, len(FEATURES)), dtype=np.float32)
        with torch.no_grad():
            values_before = ref_critic(torch.from_numpy(x))[:, 0].numpy().astype(np.float64)
        actions = batch_actions(HEADS[head], rng, 256)
        returns = (scale * rng.standard_normal(256)).astype(np.float32)
        losses = a2c_gradients(params, x, actions, returns, ENTROPY, VALUE)
        ours.step()
        expected = torch_step(ref_actor, ref_critic, theirs, x, actions, returns)
        np.testing.assert_allclose(losses[:3], expected[:3], rtol=1e-4, atol=1e-6)
        assert losses.entropy > 0  # the entropy itself, which the loss subtracts (times its weight)
        ev = 1 - np.var(returns - values_before) / np.var(returns)
        assert losses.explained_variance == pytest.approx(ev, rel=1e-3, abs=1e-4)
    for mine, ref in ((actor, ref_actor), (critic, ref_critic)):
        for (name, p), q in zip(mine.named_parameters(), ref.parameters()):
            np.testing.assert_allclose(p.detach().numpy(), q.detach().numpy(), atol=2e-5, err_msg=name)


def test_tanh_networks_match_torch_too():
    rng = np.random.default_rng(3)
    actor, critic = initial_networks(FEATURES, (16, 16), seed=2, activation="tanh")
    ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    params = FlatParameters(actor, critic)
    ours = Optimizer("adam", params, 0.01, CLIP)
    theirs = torch.optim.Adam([*ref_actor.parameters(), *ref_critic.parameters()], lr=0.01)
    for _ in range(3):
        x = rng.random((128, len(FEATURES)), dtype=np.float32)
        actions, returns = rng.integers(0, 3, 128), rng.standard_normal(128).astype(np.float32)
        a2c_gradients(params, x, actions, returns, ENTROPY, VALUE)
        ours.step()
        torch_step(ref_actor, ref_critic, theirs, x, actions, returns)
    for (name, p), q in zip(actor.named_parameters(), ref_actor.parameters()):
        np.testing.assert_allclose(p.detach().numpy(), q.detach().numpy(), atol=2e-5, err_msg=name)


def test_torch_parameters_are_views_of_the_buffer():
    actor, critic = initial_networks(FEATURES[:3], 8, seed=0)
    before = actor.state_dict()["0.weight"].clone()
    params = FlatParameters(actor, critic)
    assert torch.equal(actor.state_dict()["0.weight"], before)
    params.data[:] = 0
    assert not actor[0].weight.detach().numpy().any() and not critic[2].bias.item()


def test_the_paper_network_is_one_spec_and_keeps_its_stored_form():
    actor, critic = initial_networks(FEATURES, 32, seed=0)
    assert actor.spec == NetworkSpec(len(FEATURES), (32,), categorical(3))
    assert actor.spec.to_dict() == {"type": "mlp-leakyrelu", "inputs": len(FEATURES), "hidden": 32, "outputs": 3}
    assert list(actor.state_dict()) == ["0.weight", "0.bias", "2.weight", "2.bias"]
    deep = NetworkSpec(12, (64, 64), HEADS["gaussian"])
    assert NetworkSpec.from_dict(deep.to_dict()) == deep
    assert list(deep.module().state_dict()) == ["log_std", "0.weight", "0.bias", "2.weight", "2.bias", "4.weight",
                                                "4.bias"] and deep.keys()[-1] == "log_std"


@pytest.mark.parametrize("make, message", [
    (lambda: NetworkSpec(12, (0,)), "at least 1 unit"),
    (lambda: NetworkSpec(12, ()), "at least one hidden layer"),
    (lambda: NetworkSpec(12, (8,), activation="relu6"), "activation must be one of"),
    (lambda: gaussian(2, [0.0], [1.0]), "needs 2 low and high bounds"),
    (lambda: gaussian(1, [1.0], [0.0]), "low < high"),
    (lambda: categorical(0), "at least 1 output"),
])
def test_a_bad_spec_is_refused_with_its_reason(make, message):
    with pytest.raises(InputError, match=message):
        make()


def ppo_step(actor, critic, optimizer, x, actions, old, advantages, returns, clip):
    from lifelong.agents.update import reference_ppo_loss

    loss = reference_ppo_loss(actor, critic, *(torch.from_numpy(v) for v in (x, actions, old, advantages, returns)),
                              clip, ENTROPY, VALUE)
    return reference_step(loss, actor, critic, optimizer)


@pytest.mark.parametrize("hidden", [(32,), (16, 12)], ids=["1-layer", "2-layers"])
@pytest.mark.parametrize("head", list(HEADS))
def test_the_ppo_step_matches_torch(hidden, head):
    """The clipped surrogate's gradient, with samples on both sides of the clip range (old log-probabilities
    drawn far from the current ones) and advantages of both signs."""
    from lifelong.agents.update import ppo_gradients

    rng = np.random.default_rng(5)
    actor, critic = initial_networks(FEATURES, hidden, seed=4, head=HEADS[head])
    ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    params = FlatParameters(actor, critic)
    ours = Optimizer("adam", params, 0.003, CLIP)
    theirs = torch.optim.Adam([*ref_actor.parameters(), *ref_critic.parameters()], lr=0.003)
    clipped_some = False
    for _ in range(4):
        x = rng.random((128, len(FEATURES)), dtype=np.float32)
        actions = batch_actions(HEADS[head], rng, 128)
        old = (rng.standard_normal(128) - 1.5).astype(np.float32)
        advantages = rng.standard_normal(128).astype(np.float32)
        returns = rng.standard_normal(128).astype(np.float32)
        losses = ppo_gradients(params, x, actions, old, advantages, returns, 0.2, ENTROPY, VALUE)
        with torch.no_grad():
            out = ref_actor(torch.from_numpy(x))
            if head == "gaussian":
                dist = torch.distributions.Normal(out, ref_actor.log_std.exp())
                log_prob = dist.log_prob(torch.from_numpy(actions)).sum(dim=1)
            else:
                log_prob = torch.log_softmax(out, 1).gather(1, torch.from_numpy(actions)[:, None]).squeeze(1)
            ratio = torch.exp(log_prob - torch.from_numpy(old)).numpy()
        outside = np.mean((ratio < 0.8) | (ratio > 1.2))
        clipped_some |= 0.05 < outside < 0.95  # both branches of the min are exercised
        ours.step()
        expected = ppo_step(ref_actor, ref_critic, theirs, x, actions, old, advantages, returns, 0.2)
        np.testing.assert_allclose(losses[:3], expected[:3], rtol=1e-4, atol=1e-6)
    assert clipped_some
    for mine, ref in ((actor, ref_actor), (critic, ref_critic)):
        for (name, p), q in zip(mine.named_parameters(), ref.parameters()):
            np.testing.assert_allclose(p.detach().numpy(), q.detach().numpy(), atol=2e-5, err_msg=name)


@pytest.mark.parametrize("actions", [1, 2, 3])
def test_the_fused_gaussian_ppo_head_gives_the_numpy_paths_bits(actions):
    """PPO's surrogate through a Gaussian head in one numba pass: every gradient bit and loss as the numpy
    operations it replaces, on batches clipped and not, with and without an entropy bonus."""
    from lifelong.agents.update import ppo_gradients

    head = gaussian(actions, [-1.0] * actions, [1.0] * actions, log_std_init=-0.7)
    for seed in range(12):
        rng = np.random.default_rng(seed)
        fused, plain = (FlatParameters(*initial_networks(FEATURES, (16, 12), seed=seed, head=head)) for _ in "ab")
        n = int(rng.integers(1, 130))
        x = rng.random((n, len(FEATURES)), dtype=np.float32)
        batch = [(rng.standard_normal((n, actions)) * 2).astype(np.float32),
                 (rng.standard_normal(n) * 2 - 1.5).astype(np.float32),
                 rng.standard_normal(n).astype(np.float32), rng.standard_normal(n).astype(np.float32)]
        entropy = 0.01 * (seed % 2)
        a = ppo_gradients(fused, x, *batch, 0.2, entropy, 0.5)
        b = ppo_gradients(plain, x, *batch, 0.2, entropy, 0.5, fused=False)
        assert a == b and np.array_equal(fused.grad.view(np.uint32), plain.grad.view(np.uint32))


def test_clipping_scales_actor_and_critic_each_to_the_norm_in_sequential_order():
    from lifelong.agents.update import _clip_pair

    def reference(part, max_norm):
        total = 0.0
        for g in part:
            total += float(np.float32(g) * np.float32(g))
        coef = max_norm / (math.sqrt(total) + 1e-6)
        return (part.astype(np.float64) * coef).astype(np.float32) if coef < 1.0 else part

    rng = np.random.default_rng(5)
    for split, size, scale in [(700, 1300, 1.0), (10, 1300, 0.001), (1290, 1300, 30.0), (1, 2, 5.0)]:
        grad = (rng.standard_normal(size) * scale).astype(np.float32)
        expected = np.concatenate([reference(grad[:split], 0.5), reference(grad[split:], 0.5)])
        _clip_pair(grad, split, 0.5, False)
        np.testing.assert_array_equal(grad, expected)


def test_joint_clipping_scales_both_networks_by_one_factor_from_their_norm_together():
    """``grad_clip="joint"``, Stable-Baselines3's: ``clip_grad_norm_`` over every parameter at once."""
    from lifelong.agents.update import _clip_pair

    rng = np.random.default_rng(8)
    for split, size, scale in [(700, 1300, 1.0), (10, 1300, 0.001), (1290, 1300, 30.0)]:
        grad = (rng.standard_normal(size) * scale).astype(np.float32)
        total = sum(float(g) * float(g) for g in grad)
        coef = 0.5 / (math.sqrt(total) + 1e-6)
        expected = (grad.astype(np.float64) * coef).astype(np.float32) if coef < 1.0 else grad.copy()
        _clip_pair(grad, split, 0.5, True)
        np.testing.assert_allclose(grad, expected, rtol=1e-6)  # the norm's sum, in order, as float32 products
        if coef < 1.0:
            assert np.linalg.norm(grad.astype(np.float64)) == pytest.approx(0.5, rel=1e-5)
    with pytest.raises(InputError, match="grad_clip must be one of per-network, joint"):
        Optimizer("adam", FlatParameters(*initial_networks(FEATURES, 4, seed=0)), 0.01, CLIP, "both")


@pytest.mark.parametrize("activation,clip", [("leaky_relu", "per-network"), ("tanh", "per-network"),
                                             ("leaky_relu", "joint")])
def test_a_ppo_epoch_in_one_call_is_the_minibatch_loop_bit_for_bit(activation, clip):
    from lifelong.agents import ppo_epoch
    from lifelong.agents.update import ppo_gradients
    from lifelong.numerics import linalg

    def learner():
        actor, critic = initial_networks(FEATURES, (16, 8), seed=4, head=HEADS["gaussian"], activation=activation)
        params = FlatParameters(actor, critic)
        return params, Optimizer("adam", params, 0.01, CLIP, clip)

    rng = np.random.default_rng(6)
    n = 200  # three minibatches of 64 and one of 8
    batch = (rng.random((n, len(FEATURES)), dtype=np.float32), rng.standard_normal((n, 2)).astype(np.float32),
             rng.standard_normal(n) - 1.5, rng.standard_normal(n), rng.standard_normal(n).astype(np.float32))
    loop_params, loop_opt = learner()
    for _ in range(2):
        for start in range(0, n, 64):
            x, actions, old, adv, returns = (a[start:start + 64] for a in batch)
            expected = ppo_gradients(loop_params, x, actions, old, linalg.standardized(adv), returns, 0.2, 0.01, VALUE)
            loop_opt.step()
    params, opt = learner()
    assert ppo_epoch.fits(params, opt)
    for _ in range(2):
        losses = ppo_epoch.epoch(params, opt, *batch, 64, True, 0.2, 0.01, VALUE)
    np.testing.assert_array_equal(params.data, loop_params.data)
    np.testing.assert_array_equal(opt.m, loop_opt.m)
    assert opt.steps == loop_opt.steps == 8 and losses == expected


def test_a_ppo_epoch_stops_at_a_non_finite_loss_before_its_step():
    from lifelong.agents import ppo_epoch

    actor, critic = initial_networks(FEATURES, (8,), seed=4, head=HEADS["gaussian"])
    params = FlatParameters(actor, critic)
    opt = Optimizer("adam", params, 0.01, CLIP)
    rng = np.random.default_rng(7)
    n = 128
    returns = rng.standard_normal(n).astype(np.float32)
    returns[100] = np.inf  # the second minibatch's critic loss is inf
    batch = (rng.random((n, len(FEATURES)), dtype=np.float32), rng.standard_normal((n, 2)).astype(np.float32),
             rng.standard_normal(n), rng.standard_normal(n), returns)
    losses = ppo_epoch.epoch(params, opt, *batch, 64, True, 0.2, 0.0, VALUE)
    assert not losses.finite() and opt.steps == 1
