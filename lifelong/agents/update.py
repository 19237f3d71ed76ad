"""The A2C gradient step written out by hand: losses, backpropagation, gradient clipping and the optimizer.

Why not autograd: for two 12-32-3 networks and a 512-sample batch, torch spends almost all of a step in
per-operation overhead (about 2 ms, more than collecting the batch). The same step in a few numpy matrix
products and small numba loops takes an eighth of that. ``tests/lifelong/test_update.py`` holds
it equal to torch's autograd, ``clip_grad_norm_`` and ``Adam`` / ``RMSprop`` on the same batch.

The parameters of both networks live in one float32 buffer; the torch modules' parameters are rebound to
views of it, so ``state_dict()``, :class:`NumpyForward` and ``copy_into`` see every update without copies.
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numpy as np
import torch
from numba import njit
from torch import nn

from lifelong.agents import networks
from lifelong.agents.networks import NEGATIVE_SLOPE
from lifelong.arenas.kernel_cache import forget_if_changed

ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8
RMSPROP_ALPHA = 0.99
RMSPROP_EPS = 1e-8
"""torch's defaults, so that a stored hyperparameter set means the same as with torch's optimizers."""


class Layers(NamedTuple):
    """Views of one network's parameters (or their gradients) in the flat buffer."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray


def _parameters(net: nn.Sequential) -> tuple[torch.Tensor, ...]:
    return net[0].weight, net[0].bias, net[2].weight, net[2].bias


def _views(buffer: np.ndarray, net: nn.Sequential, offset: int) -> tuple[Layers, int]:
    views = []
    for p in _parameters(net):
        views.append(buffer[offset:offset + p.numel()].reshape(p.shape))
        offset += p.numel()
    return Layers(*views), offset


class FlatParameters:
    """Actor and critic parameters in one buffer, with gradient and optimizer-state buffers of the same layout."""

    def __init__(self, actor: nn.Sequential, critic: nn.Sequential) -> None:
        size = sum(p.numel() for p in (*actor.parameters(), *critic.parameters()))
        self.data = np.empty(size, np.float32)
        self.grad = np.zeros(size, np.float32)
        self.actor, split = _views(self.data, actor, 0)
        self.critic, _ = _views(self.data, critic, split)
        self.actor_grad, _ = _views(self.grad, actor, 0)
        self.critic_grad, _ = _views(self.grad, critic, split)
        self.split = split
        with torch.no_grad():
            for net, views in ((actor, self.actor), (critic, self.critic)):
                for p, view in zip(_parameters(net), views):
                    view[...] = p.detach().numpy()
                    p.data = torch.from_numpy(view)


class Losses(NamedTuple):
    policy: float
    entropy: float
    """Mean negative entropy (what the entropy bonus minimises)."""
    value: float
    """Critic loss, value_coef x mean squared error."""
    explained_variance: float = math.nan
    """1 - Var(R - V) / Var(R) over the batch: 1 is a perfect critic, 0 no better than a constant; NaN when
    the returns do not vary. Not a loss: it never stops training."""

    def finite(self) -> bool:
        """Whether the losses (not the explained variance) are finite."""
        return math.isfinite(self.policy) and math.isfinite(self.entropy) and math.isfinite(self.value)


@njit(cache=True)
def _leaky_relu(pre, bias, h):
    """``pre += bias`` and ``h = LeakyReLU(pre)`` in one pass."""
    for i in range(pre.shape[0]):
        for j in range(pre.shape[1]):
            z = pre[i, j] + bias[j]
            pre[i, j] = z
            h[i, j] = z if z > 0 else NEGATIVE_SLOPE * z


@njit(cache=True)
def _leaky_relu_backward(d_h, pre, d_bias):
    """``d_h`` becomes d loss / d pre-activation in place; its column sums go to ``d_bias``."""
    d_bias[:] = 0
    for i in range(d_h.shape[0]):
        for j in range(d_h.shape[1]):
            if pre[i, j] <= 0:
                d_h[i, j] *= NEGATIVE_SLOPE
            d_bias[j] += d_h[i, j]


@njit(cache=True)
def _actor_head(logits, actions, advantages, entropy_coef, d_logits):
    """Softmax policy loss and entropy bonus: writes d loss / d logits, returns (policy loss, -entropy).

    d/dz of -log pi(a) A is (pi - onehot(a)) A; d/dz_j of sum_k pi_k log pi_k is pi_j (log pi_j - that sum).
    """
    n, k = logits.shape
    probs = np.empty(k)
    log_probs = np.empty(k)
    policy, neg_entropy = 0.0, 0.0
    for i in range(n):
        top = logits[i, 0]
        for a in range(1, k):
            top = max(top, logits[i, a])
        total = 0.0
        for a in range(k):
            probs[a] = math.exp(logits[i, a] - top)
            total += probs[a]
        log_total = math.log(total)
        row = 0.0
        for a in range(k):
            probs[a] /= total
            log_probs[a] = logits[i, a] - top - log_total
            row += probs[a] * log_probs[a]
        adv = advantages[i]
        for a in range(k):
            d_logits[i, a] = probs[a] * (adv + entropy_coef * (log_probs[a] - row)) / n
        d_logits[i, actions[i]] -= adv / n
        policy -= log_probs[actions[i]] * adv
        neg_entropy += row
    return policy / n, neg_entropy / n


def _forward(layers: Layers, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pre = x @ layers.w1.T
    h = np.empty_like(pre)
    _leaky_relu(pre, layers.b1, h)
    out = h @ layers.w2.T
    out += layers.b2
    return pre, h, out


def _backward(layers: Layers, grads: Layers, x: np.ndarray, pre: np.ndarray, h: np.ndarray,
              d_out: np.ndarray) -> None:
    """Write d loss / d parameters into ``grads`` given d loss / d output."""
    np.matmul(d_out.T, h, out=grads.w2)
    np.sum(d_out, axis=0, out=grads.b2)
    d_pre = d_out @ layers.w2
    _leaky_relu_backward(d_pre, pre, grads.b1)
    np.matmul(d_pre.T, x, out=grads.w1)


def a2c_gradients(params: FlatParameters, x: np.ndarray, actions: np.ndarray, returns: np.ndarray,
                  entropy_coef: float, value_coef: float) -> Losses:
    """Gradients of the A2C losses into ``params.grad``; returns the losses.

    Actor: ``-mean(log pi(a|s) A) - entropy_coef mean(H(pi(.|s)))`` with ``A = R - V(s)`` held constant;
    critic: ``value_coef mean((R - V(s))^2)``.
    """
    n = len(x)
    pre_c, h_c, values = _forward(params.critic, x)
    error = values[:, 0] - returns
    _backward(params.critic, params.critic_grad, x, pre_c, h_c, ((2.0 * value_coef / n) * error)[:, None])
    pre_a, h_a, logits = _forward(params.actor, x)
    d_logits = np.empty_like(logits)
    policy, neg_entropy = _actor_head(logits, actions, -error, entropy_coef, d_logits)
    _backward(params.actor, params.actor_grad, x, pre_a, h_a, d_logits)
    squared_error = float(error @ error) / n
    return Losses(policy, neg_entropy, value_coef * squared_error, _explained_variance(returns, error, squared_error))


def _explained_variance(returns: np.ndarray, error: np.ndarray, squared_error: float) -> float:
    """1 - Var(R - V) / Var(R), from sums the update computes anyway (a few microseconds a batch)."""
    n = len(returns)
    mean_returns = float(returns.sum()) / n
    var_returns = float(returns @ returns) / n - mean_returns * mean_returns
    if var_returns <= 0:
        return math.nan
    mean_error = float(error.sum()) / n
    return 1.0 - (squared_error - mean_error * mean_error) / var_returns


@njit(cache=True)
def _clip(grad, max_norm):
    """torch's ``clip_grad_norm_``: scale ``grad`` so its 2-norm is at most ``max_norm``."""
    total = 0.0
    for i in range(grad.shape[0]):
        total += grad[i] * grad[i]
    coef = max_norm / (math.sqrt(total) + 1e-6)
    if coef < 1.0:
        for i in range(grad.shape[0]):
            grad[i] *= coef


@njit(cache=True)
def _adam(data, grad, m, v, step, lr, beta1, beta2, eps):
    step_size = lr / (1.0 - beta1 ** step)
    correction2 = math.sqrt(1.0 - beta2 ** step)
    for i in range(data.shape[0]):
        g = grad[i]
        m[i] += (1.0 - beta1) * (g - m[i])
        v[i] = beta2 * v[i] + (1.0 - beta2) * g * g
        data[i] -= step_size * m[i] / (math.sqrt(v[i]) / correction2 + eps)


@njit(cache=True)
def _rmsprop(data, grad, v, lr, alpha, eps):
    for i in range(data.shape[0]):
        g = grad[i]
        v[i] = alpha * v[i] + (1.0 - alpha) * g * g
        data[i] -= lr * g / (math.sqrt(v[i]) + eps)


class Optimizer:
    """Adam or RMSprop over a :class:`FlatParameters` buffer, clipping each network's gradient first.

    Its state (moments and step count) is plain arrays, which checkpoints store so a resumed run continues
    exactly where it stopped.
    """

    KINDS = ("adam", "rmsprop")

    def __init__(self, kind: str, params: FlatParameters, lr: float, max_grad_norm: float) -> None:
        if kind not in self.KINDS:
            raise ValueError(kind)
        self.kind, self.params, self.lr, self.max_grad_norm = kind, params, lr, max_grad_norm
        self.m = np.zeros_like(params.data)
        self.v = np.zeros_like(params.data)
        self.steps = 0

    def step(self) -> None:
        p = self.params
        _clip(p.grad[:p.split], self.max_grad_norm)
        _clip(p.grad[p.split:], self.max_grad_norm)
        self.steps += 1
        if self.kind == "adam":
            _adam(p.data, p.grad, self.m, self.v, self.steps, self.lr, *ADAM_BETAS, ADAM_EPS)
        else:
            _rmsprop(p.data, p.grad, self.v, self.lr, RMSPROP_ALPHA, RMSPROP_EPS)


forget_if_changed(sys.modules[__name__], networks)  # kernels above compile NEGATIVE_SLOPE in
