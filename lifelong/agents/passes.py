"""An MLP's forward and backward pass for the hand-written update, each one numba call at any depth.

Why one call: a Burger minibatch (64 samples, 38-64-64 networks) is about ten small matrix products a network,
and calling them one by one from Python, with an array allocated and transposed between each, cost as much
again as the products (a third of a PPO minibatch). The loops are :mod:`lifelong.numerics.linalg`'s, in the same
order and float32 throughout, so the bits are those of the layer-by-layer code they replace.

Layouts: hidden layers are kept unit-major, (units, batch), so the fixed-order products run along the batch;
each layer's input is also kept sample-major, (batch, width), the other factor of its weight gradient. All of
a pass's intermediates live in three flat float32 buffers (:class:`Activations`), one slice a layer.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from lifelong.agents.spec import NEGATIVE_SLOPE
from lifelong.numerics import linalg
from lifelong.numerics import portable_math as pm


class Activations(NamedTuple):
    """What :func:`backward` needs of a :func:`forward`: the batch, and each hidden layer's pre-activations and
    outputs (unit-major) and its output again sample-major (the next layer's input), layer after layer."""

    x: np.ndarray
    pre: np.ndarray
    hidden: np.ndarray
    inputs: np.ndarray


@njit(cache=True, error_model="numpy")
def _leaky_relu(pre, bias, h):
    """``pre += bias`` and ``h = LeakyReLU(pre)`` in one pass; one row a unit, one column a sample."""
    for j in range(pre.shape[0]):
        b = bias[j]
        for i in range(pre.shape[1]):
            z = pre[j, i] + b
            pre[j, i] = z
            h[j, i] = z if z > 0 else NEGATIVE_SLOPE * z


@njit(cache=True, error_model="numpy")
def _tanh(pre, bias, h):
    for j in range(pre.shape[0]):
        b = bias[j]
        for i in range(pre.shape[1]):
            z = pre[j, i] + b
            pre[j, i] = z
            h[j, i] = pm.tanh(z)


@njit(cache=True, error_model="numpy")
def _leaky_relu_backward(d_h, pre):
    """``d_h`` becomes d loss / d pre-activation in place."""
    for j in range(d_h.shape[0]):
        for i in range(d_h.shape[1]):
            if pre[j, i] <= 0:
                d_h[j, i] *= NEGATIVE_SLOPE


@njit(cache=True, error_model="numpy")
def _tanh_backward(d_h, h):
    for j in range(d_h.shape[0]):
        for i in range(d_h.shape[1]):
            d_h[j, i] *= 1.0 - h[j, i] * h[j, i]


@njit(cache=True, error_model="numpy")
def _layer(buffer, offset, rows, columns):
    """The (rows, columns) matrix at ``offset`` of a flat buffer."""
    return buffer[offset:offset + rows * columns].reshape((rows, columns))


@njit(cache=True, error_model="numpy")
def forward_kernel(weights, biases, tanh, x, pre, hidden, inputs, out):
    """:func:`forward` into a :func:`workspace` and ``out``, for kernels that fuse a loss between the passes."""
    n, last = x.shape[0], len(weights) - 1
    h_t = np.empty((x.shape[1], n), np.float32)
    linalg.transpose(x, h_t)
    offset = 0  # a hidden layer's slice of each of the three buffers
    for i in range(last):
        units = weights[i].shape[0]
        p = _layer(pre, offset, units, n)
        h = _layer(hidden, offset, units, n)
        linalg.product(weights[i], h_t, p)
        if tanh:
            _tanh(p, biases[i], h)
        else:
            _leaky_relu(p, biases[i], h)
        linalg.transpose(h, _layer(inputs, offset, n, units))
        h_t = h
        offset += units * n
    out_t = np.empty((weights[last].shape[0], n), np.float32)
    linalg.product(weights[last], h_t, out_t)
    linalg.transpose(out_t, out)
    bias = biases[last]
    for i in range(n):
        for j in range(out.shape[1]):
            out[i, j] += bias[j]


@njit(cache=True, error_model="numpy")
def backward_kernel(weights, grad_weights, grad_biases, tanh, x, pre, hidden, inputs, d_out):
    """:func:`backward` from the workspace :func:`forward_kernel` filled."""
    n = x.shape[0]
    unit_offset = 0
    for i in range(len(weights) - 1):
        unit_offset += weights[i].shape[0] * n
    d = d_out
    for i in range(len(weights) - 1, -1, -1):
        if i == 0:
            layer_input = x
        else:
            units = weights[i - 1].shape[0]
            unit_offset -= units * n
            layer_input = _layer(inputs, unit_offset, n, units)
        linalg.weight_gradient(d, layer_input, grad_weights[i])
        linalg.column_sums(d, grad_biases[i])
        if i == 0:
            return
        d_t = np.empty((d.shape[1], n), np.float32)
        linalg.transpose(d, d_t)
        d_prev = np.empty((weights[i].shape[1], n), np.float32)
        linalg.product_tn(weights[i], d_t, d_prev)
        if tanh:
            _tanh_backward(d_prev, _layer(hidden, unit_offset, units, n))
        else:
            _leaky_relu_backward(d_prev, _layer(pre, unit_offset, units, n))
        d = np.empty((n, units), np.float32)
        linalg.transpose(d_prev, d)


def workspace(weights: tuple[np.ndarray, ...], x: np.ndarray) -> Activations:
    """Room for a pass over batch ``x`` (made float32 and contiguous): what the kernels fill in."""
    x = np.ascontiguousarray(x, np.float32)
    size = len(x) * sum(w.shape[0] for w in weights[:-1])
    return Activations(x, np.empty(size, np.float32), np.empty(size, np.float32), np.empty(size, np.float32))


def forward(weights: tuple[np.ndarray, ...], biases: tuple[np.ndarray, ...], tanh: bool,
            x: np.ndarray) -> tuple[Activations, np.ndarray]:
    """The network's output for batch ``x``, (batch, outputs) float32, and what :func:`backward` needs."""
    cache = workspace(weights, x)
    out = np.empty((len(cache.x), weights[-1].shape[0]), np.float32)
    forward_kernel(weights, biases, tanh, *cache, out)
    return cache, out


def backward(weights: tuple[np.ndarray, ...], grad_weights: tuple[np.ndarray, ...],
             grad_biases: tuple[np.ndarray, ...], tanh: bool, cache: Activations, d_out: np.ndarray) -> None:
    """Write d loss / d parameters into the gradient views given d loss / d output, (batch, outputs)."""
    backward_kernel(weights, grad_weights, grad_biases, tanh, *cache, np.ascontiguousarray(d_out, np.float32))


@njit(cache=True, error_model="numpy")
def value_gradients_kernel(weights, biases, grad_weights, grad_biases, tanh, x, returns, scale, pre, hidden, inputs):
    """:func:`value_gradients` with its workspace given and its scale, 2 value_coef / batch, in float32."""
    n = x.shape[0]
    values = np.empty((n, 1), np.float32)
    forward_kernel(weights, biases, tanh, x, pre, hidden, inputs, values)
    error = np.empty(n, np.float32)
    d_out = np.empty((n, 1), np.float32)
    for i in range(n):
        error[i] = values[i, 0] - returns[i]
        d_out[i, 0] = scale * error[i]
    backward_kernel(weights, grad_weights, grad_biases, tanh, x, pre, hidden, inputs, d_out)
    return error


def value_gradients(weights: tuple[np.ndarray, ...], biases: tuple[np.ndarray, ...],
                    grad_weights: tuple[np.ndarray, ...], grad_biases: tuple[np.ndarray, ...], tanh: bool,
                    x: np.ndarray, returns: np.ndarray, value_coef: float) -> np.ndarray:
    """A critic's loss, ``value_coef mean((R - V(s))^2)``, into its gradient views in one call; returns
    V(s) - R (float32). The forward, the loss and the backward pass as :func:`forward` and :func:`backward`."""
    x, *work = workspace(weights, x)
    # numpy rounds the Python float to float32 before it multiplies a float32 array (NEP 50)
    scale = np.float32(2.0 * value_coef / len(x))
    return value_gradients_kernel(weights, biases, grad_weights, grad_biases, tanh, x,
                                  np.ascontiguousarray(returns, np.float32), scale, *work)


@njit(cache=True, error_model="numpy")
def _evaluate_leaky(weights, biases, slope, x, out):
    n, last = x.shape[0], len(weights) - 1
    h_t = np.empty((x.shape[1], n), np.float32)
    linalg.transpose(x, h_t)
    for i in range(last):
        pre = np.empty((weights[i].shape[0], n), np.float32)
        linalg.product(weights[i], h_t, pre)
        bias = biases[i]
        for j in range(pre.shape[0]):
            for k in range(n):
                z = pre[j, k] + bias[j]
                y = slope * z
                pre[j, k] = z if z >= y else y
        h_t = pre
    out_t = np.empty((weights[last].shape[0], n), np.float32)
    linalg.product(weights[last], h_t, out_t)
    linalg.transpose(out_t, out)
    bias = biases[last]
    for k in range(n):
        for j in range(out.shape[1]):
            out[k, j] += bias[j]


def evaluate_leaky(weights: tuple[np.ndarray, ...], biases: tuple[np.ndarray, ...], x: np.ndarray) -> np.ndarray:
    """A LeakyReLU network's output for batch ``x`` with :meth:`NetworkSpec.forward`'s bits (the rollout's and
    evaluation's forward: its numpy activation multiplies by the slope rounded to float32), in one call."""
    x = np.ascontiguousarray(x, np.float32)
    out = np.empty((len(x), weights[-1].shape[0]), np.float32)
    _evaluate_leaky(weights, biases, np.float32(NEGATIVE_SLOPE), x, out)
    return out


@njit(cache=True, error_model="numpy")
def _stacked_leaky(weights_t, biases, slope, obs, rows, columns, out):
    width = columns.shape[1]
    for w in weights_t:
        width = max(width, w.shape[2])
    a = np.empty(width, np.float32)
    b = np.empty(width, np.float32)
    last = len(weights_t) - 1
    for g in range(rows.shape[0]):
        r, fan_in = rows[g], columns.shape[1]
        for k in range(fan_in):
            a[k] = np.float32(obs[r, columns[g, k]])
        for layer in range(last + 1):
            w, bias = weights_t[layer], biases[layer]
            fan_out = w.shape[2]
            for j in range(fan_out):
                b[j] = 0
            for p in range(fan_in):
                xp = a[p]
                for j in range(fan_out):
                    b[j] += xp * w[g, p, j]
            if layer < last:
                for j in range(fan_out):
                    z = b[j] + bias[g, j]
                    y = slope * z
                    b[j] = z if z >= y else y
            else:
                for j in range(fan_out):
                    out[r, j] = b[j] + bias[g, j]
            a, b = b, a
            fan_in = fan_out


class StackedLeaky:
    """Many LeakyReLU networks of one shape, network ``g`` reading columns ``columns[g]`` of state row
    ``rows[g]``: all their outputs in one call, each with :func:`evaluate_leaky`'s bits (the same sums in the
    same order), so a test phase's hundreds of distinct skills cost one kernel a step, not one numpy pass each."""

    def __init__(self, layers: list[tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]], rows: np.ndarray,
                 columns: np.ndarray) -> None:
        """``layers[g]``: network g's (weights, biases), weights (out, in) as :func:`evaluate_leaky` takes them."""
        depth = len(layers[0][0])
        self.weights_t = tuple(np.ascontiguousarray(np.stack([w[i].T for w, _ in layers]), np.float32)
                               for i in range(depth))
        self.biases = tuple(np.ascontiguousarray(np.stack([b[i] for _, b in layers]), np.float32)
                            for i in range(depth))
        self.rows = np.ascontiguousarray(rows, np.int64)
        self.columns = np.ascontiguousarray(columns, np.int64)

    def __call__(self, obs: np.ndarray, out: np.ndarray) -> None:
        """Write network g's output for ``obs[rows[g], columns[g]]`` into ``out[rows[g]]``."""
        _stacked_leaky(self.weights_t, self.biases, np.float32(NEGATIVE_SLOPE), obs, self.rows, self.columns, out)
