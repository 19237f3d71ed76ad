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
            assert forward.leaky_layers is not None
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


def test_an_orthogonal_init_is_sb3s_and_keeps_a_features_column_whatever_the_representation():
    """Stable-Baselines3's initialization (``weight_init="orthogonal"``): orthogonal weights times its gains, zero
    biases; a feature's first-layer column still depends on the seed and its name alone, so skills of one seed
    share their starting point (what averaging and task arithmetic rely on); and torch's default is untouched."""
    from lifelong.agents.networks import HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN
    from lifelong.agents.spec import gaussian

    head = gaussian(2, [-1, -1], [1, 1])
    actor, critic = initial_networks(FEATURES, (16, 16), seed=3, head=head, weight_init="orthogonal")
    for net, out_gain in ((actor, POLICY_GAIN), (critic, VALUE_GAIN)):
        state = {k: v.double().numpy() for k, v in net.state_dict().items()}
        np.testing.assert_allclose(np.linalg.norm(state["0.weight"], axis=0), HIDDEN_GAIN, rtol=1e-6)
        square = state["2.weight"]
        np.testing.assert_allclose(square @ square.T, HIDDEN_GAIN**2 * np.eye(16), atol=1e-5)
        out = state["4.weight"]  # (outputs, 16): orthonormal rows, times the output's gain
        np.testing.assert_allclose(out @ out.T, out_gain**2 * np.eye(len(out)), atol=1e-6 * out_gain)
        assert all(not state[k].any() for k in ("0.bias", "2.bias", "4.bias"))
    cut, _ = initial_networks(("c", "gL"), (16, 16), seed=3, head=head, weight_init="orthogonal")
    assert torch.equal(cut[0].weight, actor[0].weight[:, [11, 8]]) and torch.equal(cut[2].weight, actor[2].weight)
    again, _ = initial_networks(FEATURES, (16, 16), seed=3, head=head, weight_init="orthogonal")
    assert all(torch.equal(a, b) for a, b in zip(again.state_dict().values(), actor.state_dict().values()))
    other, _ = initial_networks(FEATURES, (16, 16), seed=4, head=head, weight_init="orthogonal")
    assert not torch.equal(other[2].weight, actor[2].weight)
    default, _ = initial_networks(FEATURES, (16, 16), seed=3, head=head)
    assert default[0].bias.abs().sum() > 0  # torch's default draws its biases too


def test_weight_init_and_grad_clip_are_checked_settings_stored_only_when_not_the_default():
    import pytest

    from lifelong import A2CConfig, PPOConfig
    from lifelong.agents.learners import config_from_stored
    from lifelong.errors import InputError

    stored = A2CConfig().stored()  # every skill stored before the choices keeps its record
    assert "weight_init" not in stored and "grad_clip" not in stored
    record = PPOConfig(weight_init="orthogonal", grad_clip="joint").stored()
    assert record["weight_init"] == "orthogonal" and record["grad_clip"] == "joint"
    assert config_from_stored(record) == PPOConfig(weight_init="orthogonal", grad_clip="joint")
    with pytest.raises(InputError, match="grad_clip must be one of per-network, joint, got 'both'"):
        A2CConfig(grad_clip="both")
    with pytest.raises(InputError, match="weight_init must be one of torch, orthogonal, got 'xavier'"):
        PPOConfig(weight_init="xavier")


def test_stacked_leaky_networks_give_each_networks_own_bits_from_its_own_columns():
    from lifelong.agents.passes import StackedLeaky, evaluate_leaky

    rng = np.random.default_rng(7)
    for shapes in ([(64, 38), (64, 64), (2, 64)], [(5, 3), (1, 5)], [(9, 12), (4, 9), (3, 4), (2, 3)]):
        nets = [(tuple(rng.standard_normal(s).astype(np.float32) for s in shapes),
                 tuple(rng.standard_normal(s[0]).astype(np.float32) for s in shapes)) for _ in range(6)]
        obs = (rng.standard_normal((9, 40)) * 3).astype(np.float32)
        rows = rng.permutation(9)[:6]
        columns = np.array([rng.permutation(40)[:shapes[0][1]] for _ in rows])
        out = np.full((9, shapes[-1][0]), np.nan)
        StackedLeaky(nets, rows, columns)(obs, out)
        for g, (row, cols) in enumerate(zip(rows, columns)):
            alone = evaluate_leaky(*nets[g], obs[row:row + 1, cols])[0]
            np.testing.assert_array_equal(out[row], alone.astype(np.float64))
        untouched = np.setdiff1d(np.arange(9), rows)
        assert np.isnan(out[untouched]).all()
