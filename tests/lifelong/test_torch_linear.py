"""The distillation's fixed-order linear layer: torch's product and gradients, to float32 rounding."""

from __future__ import annotations

import torch

from lifelong.agents.torch_linear import linear
from lifelong.numerics import linalg


def test_linear_is_torch_product_forward_and_backward():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(37, 12, generator=g, requires_grad=True)
    w = torch.randn(5, 12, generator=g, requires_grad=True)
    upstream = torch.randn(37, 5, generator=g)
    (linear(x, w) * upstream).sum().backward()
    ours = x.grad.clone(), w.grad.clone()
    x.grad = w.grad = None
    expected = x @ w.T
    (expected * upstream).sum().backward()
    assert torch.allclose(linear(x, w), expected, atol=1e-5)
    assert torch.allclose(ours[0], x.grad, atol=1e-5) and torch.allclose(ours[1], w.grad, atol=1e-5)


def test_linear_sums_in_fixed_order():
    """Each output element is the sum over the shared index in increasing order from +0, rounded in float32."""
    x = torch.tensor([[1e8, 1.0, -1e8, 1.0]], dtype=torch.float32)
    w = torch.ones(1, 4)
    expected = torch.tensor(0.0)
    for k in range(4):
        expected = (expected + x[0, k] * w[0, k]).to(torch.float32)
    assert linear(x, w)[0, 0] == expected == 1.0  # (1e8 + 1) rounds to 1e8 in float32, then - 1e8, then + 1
    out = torch.empty(1, 1).numpy()
    linalg.product(w.numpy(), x.numpy().T.copy(), out)
    assert out[0, 0] == 1.0


def test_other_tensors_go_to_torch():
    x, w = torch.ones(2, 3, dtype=torch.float64), torch.ones(4, 3, dtype=torch.float64)
    assert linear(x, w).dtype == torch.float64
