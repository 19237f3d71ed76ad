import numpy as np
import torch
from lifelong.arenas import FEATURES

from lifelong.agents.networks import NumpyForward, initial_networks, sample_actions


def test_task_specific_inits_are_cut_from_the_full_one():
    full_actor, full_critic = initial_networks(FEATURES, 8, seed=3)
    actor, critic = initial_networks(("gL", "c"), 8, seed=3)
    assert torch.equal(actor[0].weight, full_actor[0].weight[:, [8, 11]])
    assert torch.equal(critic[2].weight, full_critic[2].weight)
    assert not torch.equal(initial_networks(FEATURES, 8, seed=4)[0][0].weight, full_actor[0].weight)


def test_numpy_forward_matches_torch():
    actor, _ = initial_networks(FEATURES, 16, seed=0)
    x = np.random.default_rng(0).integers(0, 2, (5, 12)).astype(np.float32)
    np.testing.assert_allclose(NumpyForward(actor)(x), actor(torch.from_numpy(x)).detach().numpy(), atol=1e-6)


def test_numpy_forward_is_one_kernel_call_with_spec_forwards_bits_and_sees_updates():
    from lifelong.agents.spec import gaussian

    rng = np.random.default_rng(1)
    for hidden in (32, (64, 64), (8, 5, 3)):
        actor, critic = initial_networks(FEATURES, hidden, seed=0, head=gaussian(2, [-1, -1], [1, 1]))
        for net in (actor, critic):
            forward = NumpyForward(net)
            assert forward._layers is not None
            x = (rng.standard_normal((33, 12)) * 3).astype(np.float32)
            before = forward(x)
            np.testing.assert_array_equal(before, forward.spec.forward(forward.state, x))
            with torch.no_grad():
                net[0].bias += 1.0  # the views are the parameters: a step is seen without a copy
            assert not np.array_equal(forward(x), before)
            fresh = {k: v.detach().numpy() for k, v in net.state_dict().items()}
            np.testing.assert_array_equal(forward(x), forward.spec.forward(fresh, x))


def test_sampling_follows_the_softmax():
    logits = np.log(np.array([[0.2, 0.5, 0.3]] * 20000))
    counts = np.bincount(sample_actions(logits, np.random.default_rng(0)), minlength=3) / 20000
    np.testing.assert_allclose(counts, [0.2, 0.5, 0.3], atol=0.015)


def test_fused_policy_kernel_draws_what_numpy_draws():
    from lifelong.agents.networks import sample_policy

    actor, _ = initial_networks(FEATURES, 16, seed=1)
    with torch.no_grad():
        actor[2].weight.mul_(20)  # sharpen, so the logits matter
    forward = NumpyForward(actor)
    x = np.random.default_rng(0).integers(0, 2, (4000, 12)).astype(np.float32)
    fused = sample_policy(forward, x, np.random.default_rng(7))
    plain = sample_actions(forward(x), np.random.default_rng(7))
    assert (fused == plain).mean() > 0.999  # float32 vs float64 rounding may flip a draw on a boundary
