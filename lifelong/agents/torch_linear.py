"""``x @ w.T`` for torch tensors through the learner's fixed-order products, forward and backward, so that the
value-based operators' distillation gives the same bits on every CPU.

Why: torch hands a float32 matrix product to MKL, and MKL's small-matrix kernels differ between CPUs even in
its reproducible mode (``MKL_CBWR=COMPATIBLE``, which ``import lifelong`` sets): C1 composed by arbitration
came out as one skill on an AMD EPYC (AVX2) and another on an Intel Xeon (AVX-512), and as a third and a
fourth on the Xeon under ``MKL_CBWR=AUTO`` and ``SSE4_2``. Here every output element is the sum over the shared
index in increasing order from +0 (:mod:`lifelong.numerics.linalg`), whatever the CPU or MKL's setting.
"""

from __future__ import annotations

import numpy as np
import torch

from lifelong.numerics import linalg


def _array(t: torch.Tensor) -> np.ndarray:
    return t.detach().contiguous().numpy()


class _Linear(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, w)
        return torch.from_numpy(linalg.times_transposed(_array(x), _array(w)))

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        x, w = ctx.saved_tensors
        g = _array(grad)
        d_x = d_w = None
        if ctx.needs_input_grad[0]:
            d_x = np.empty((g.shape[0], w.shape[1]), np.float32)
            linalg.product(g, _array(w), d_x)  # grad @ w, summed over the outputs in order
        if ctx.needs_input_grad[1]:
            d_w = np.empty(tuple(w.shape), np.float32)
            linalg.weight_gradient(g, _array(x), d_w)  # grad.T @ x, summed over the batch in order
        return (None if d_x is None else torch.from_numpy(d_x)), (None if d_w is None else torch.from_numpy(d_w))


def linear(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """``x @ w.T`` for 2-D float32 CPU tensors, in fixed order (differentiable); any other goes to torch's own."""
    if (x.dtype != torch.float32 or w.dtype != torch.float32 or x.device.type != "cpu" or x.dim() != 2
            or w.dim() != 2):
        return x @ w.T
    return _Linear.apply(x, w)
