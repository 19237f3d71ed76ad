"""The fixed-order kernels that stand in for numpy's reductions give numpy's bits, and the fused passes those
of the layer-by-layer products they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from lifelong.agents import passes
from lifelong.agents.networks import initial_networks
from lifelong.agents.update import FlatParameters
from lifelong.numerics import linalg

SIZES = [*range(1, 140), 255, 256, 257, 1000, 4096, 10_007]


@pytest.mark.parametrize("n", SIZES)
def test_pairwise_sum_and_standardized_are_numpys(n):
    rng = np.random.default_rng(n)
    for scale in (1e-3, 1.0, 1e4):
        a = rng.standard_normal(n) * scale + rng.standard_normal()
        assert linalg.pairwise_sum(a, 0, n) == a.sum()
        assert linalg.pairwise_sum(a, n // 3, n) == a[n // 3:].sum()
        if n > 1:
            np.testing.assert_array_equal(linalg.standardized(a), (a - a.mean()) / (a.std() + 1e-8))


def _layer_by_layer(weights, biases, x):
    """The forward pass as separate kernel calls from Python, the order the fused pass must keep."""
    h_t = linalg.transposed(x)
    for w, b in zip(weights[:-1], biases[:-1]):
        pre = np.empty((w.shape[0], len(x)), np.float32)
        linalg.product(w, h_t, pre)
        pre += b[:, None]
        h_t = np.where(pre > 0, pre, (np.float64(0.01) * pre).astype(np.float32))
    out_t = np.empty((weights[-1].shape[0], len(x)), np.float32)
    linalg.product(weights[-1], h_t, out_t)
    return linalg.transposed(out_t) + biases[-1]


@pytest.mark.parametrize("hidden", [(32,), (64, 64), (8, 5, 3)])
@pytest.mark.parametrize("n", [1, 7, 64, 513])
def test_fused_forward_is_the_layer_by_layer_one(hidden, n):
    actor, critic = initial_networks([f"f{i}" for i in range(12)], hidden, seed=3)
    params = FlatParameters(actor, critic)
    x = np.random.default_rng(n).random((n, 12), dtype=np.float32)
    _, out = passes.forward(params.actor.weights, params.actor.biases, False, x)
    np.testing.assert_array_equal(out, _layer_by_layer(params.actor.weights, params.actor.biases, x))
