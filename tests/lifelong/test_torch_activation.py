"""The numba LeakyReLU the value-based operators distil through gives torch's bits, forward and backward."""

import numpy as np
import torch

from lifelong.agents.torch_activation import leaky_relu


def _bits(t: torch.Tensor) -> np.ndarray:
    return t.detach().numpy().view(np.uint32)


def test_leaky_relu_is_torchs_bit_for_bit_forward_and_backward():
    g = torch.Generator().manual_seed(1)
    magnitudes = torch.tensor(10.0) ** torch.randint(-44, 38, (512, 33), generator=g).float()
    z = torch.randn(512, 33, generator=g) * magnitudes
    z[0, :8] = torch.tensor([0.0, -0.0, 1e-45, -1e-45, float("inf"), -float("inf"), 3.4e38, -3.4e38])
    z[1, :2] = float("nan")
    grad = torch.randn(512, 33, generator=g) * magnitudes.flip(0)
    theirs, ours = z.clone().requires_grad_(True), z.clone().requires_grad_(True)
    torch.nn.functional.leaky_relu(theirs, 0.01).backward(grad)
    out = leaky_relu(ours, 0.01)
    out.backward(grad)
    assert np.array_equal(_bits(out), _bits(torch.nn.functional.leaky_relu(z, 0.01)))
    assert np.array_equal(_bits(ours.grad), _bits(theirs.grad))
    assert np.array_equal(_bits(leaky_relu(z.T, 0.2)), _bits(torch.nn.functional.leaky_relu(z.T, 0.2)))


def test_other_tensors_go_to_torchs_own():
    z = torch.linspace(-2, 2, 9, dtype=torch.float64, requires_grad=True)
    out = leaky_relu(z, 0.01)
    assert out.grad_fn.name() == "LeakyReluBackward0" and out.dtype == torch.float64
