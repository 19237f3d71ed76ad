"""The matrix products of the hot path as fixed-order numba loops, so a seed gives the same bits on every CPU.

Why not ``@``: numpy hands it to OpenBLAS, which picks a kernel for the CPU it finds (Haswell's on an AVX2
machine, SkylakeX's with AVX-512, Prescott's under ``OPENBLAS_CORETYPE=Prescott``), and each kernel adds the
products in its own order. A 10,000-step p1 run gave three different skills under three kernel choices on one
machine. Here every output element is the sum over the shared index in increasing order, started from zero;
the loops vectorize over another index (the batch, where they can), which changes how many elements are
computed at once but never the order within one, so a wider SIMD unit gives the same bits. A skipped zero
product is exact too (it would add +-0 to a sum that started at +0). On the e-puck's 12-32-3 networks the
update is about 1.4x slower than with BLAS and training about 7 % (``lifelong bench train``,
docs/performance.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def product(a, b, out):
    """``out = a @ b`` (a layer's forward pass, w @ x.T; backpropagation, d @ w). Four terms of the sum a pass,
    added one after another as the plain loop would: the same bits, a quarter of the loads and stores."""
    n, k = a.shape
    m = b.shape[1]
    whole = k - k % 4
    for i in range(n):
        for j in range(m):
            out[i, j] = 0
        for p in range(0, whole, 4):
            a0, a1, a2, a3 = a[i, p], a[i, p + 1], a[i, p + 2], a[i, p + 3]
            for j in range(m):
                out[i, j] = (((out[i, j] + a0 * b[p, j]) + a1 * b[p + 1, j]) + a2 * b[p + 2, j]) + a3 * b[p + 3, j]
        for p in range(whole, k):
            ap = a[i, p]
            for j in range(m):
                out[i, j] += ap * b[p, j]


@njit(cache=True, error_model="numpy")
def product_tn(a, b, out):
    """``out = a.T @ b`` (a weight's gradient: d.T @ inputs, summed over the batch in order), four rows a
    pass as in :func:`product`. Four zero factors (binary features) are skipped: they would add +-0 to a sum
    that started at +0, which changes no bit."""
    n, m1 = a.shape
    m2 = b.shape[1]
    whole = n - n % 4
    for i in range(m1):
        for j in range(m2):
            out[i, j] = 0
    for p in range(0, whole, 4):
        for i in range(m1):
            a0, a1, a2, a3 = a[p, i], a[p + 1, i], a[p + 2, i], a[p + 3, i]
            if a0 == 0 and a1 == 0 and a2 == 0 and a3 == 0:
                continue
            for j in range(m2):
                out[i, j] = (((out[i, j] + a0 * b[p, j]) + a1 * b[p + 1, j]) + a2 * b[p + 2, j]) + a3 * b[p + 3, j]
    for p in range(whole, n):
        for i in range(m1):
            ap = a[p, i]
            if ap == 0:
                continue
            for j in range(m2):
                out[i, j] += ap * b[p, j]


@njit(cache=True, error_model="numpy")
def column_sums(a, out):
    """``out = a.sum(axis=0)``, row by row in order (a bias's gradient)."""
    for j in range(a.shape[1]):
        out[j] = 0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            out[j] += a[i, j]


@njit(cache=True, error_model="numpy")
def dot(a, b):
    """``a @ b`` for two vectors, in float64, in order."""
    total = 0.0
    for i in range(a.shape[0]):
        total += float(a[i]) * float(b[i])
    return total


@njit(cache=True, error_model="numpy")
def transpose(a, out):
    """``out = a.T``, eight rows of ``a`` at a time (each column of them one contiguous run of ``out``)."""
    n, m = a.shape
    whole = n - n % 8
    for i0 in range(0, whole, 8):
        for j in range(m):
            for k in range(8):
                out[j, i0 + k] = a[i0 + k, j]
    for i in range(whole, n):
        for j in range(m):
            out[j, i] = a[i, j]


@njit(cache=True, error_model="numpy")
def orthonormal_rows(a):
    """``a``'s rows (no more of them than columns) made orthonormal by modified Gram-Schmidt, in float64 and in
    a fixed order, so that an orthogonal initialization gives the same bits on every CPU (a QR through LAPACK
    need not)."""
    q = a.astype(np.float64)
    for i in range(q.shape[0]):
        for j in range(i):
            q[i] -= dot(q[i], q[j]) * q[j]
        q[i] /= np.sqrt(dot(q[i], q[i]))
    return q


def transposed(a: np.ndarray) -> np.ndarray:
    out = np.empty((a.shape[1], a.shape[0]), a.dtype)
    transpose(a, out)
    return out


@njit(cache=True, error_model="numpy")
def weight_gradient(d, inputs, out):
    """``out = d.T @ inputs``, (outputs, inputs), summed over the batch in order; the loop runs along the wider
    of the two (a first layer of 12 inputs and 32 units vectorizes over the units)."""
    if inputs.shape[1] >= d.shape[1]:
        product_tn(d, inputs, out)
    else:
        flipped = np.empty((inputs.shape[1], d.shape[1]), out.dtype)
        product_tn(inputs, d, flipped)
        transpose(flipped, out)


WIDE_LAYER = 8
"""Outputs from which :func:`times_transposed` runs its loop along them rather than along the batch."""


def times_transposed(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``x @ w.T`` (a layer's forward pass) in the common float type of ``x`` and ``w``. A layer of
    ``WIDE_LAYER`` outputs or more is ``x @ (w.T)``, its loop along the outputs; a narrower one (an output
    layer of 1-3 units) ``(w @ x.T).T``, its loop along the batch. Each element is the same sum in the same
    order either way, so the bits are too; the first skips transposing the batch twice (4,096 x 64: 5x
    faster)."""
    x = np.ascontiguousarray(x)
    dtype = np.result_type(x.dtype, w.dtype)
    if w.shape[0] >= WIDE_LAYER:
        out = np.empty((x.shape[0], w.shape[0]), dtype)
        product(x, transposed(np.ascontiguousarray(w)), out)
        return out
    out_t = np.empty((w.shape[0], x.shape[0]), dtype)
    product(np.ascontiguousarray(w), transposed(x), out_t)
    return transposed(out_t)


def affine(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x @ w.T + b`` in the common float type of ``x`` and ``w``."""
    out = times_transposed(x, w)
    out += b
    return out


@njit(cache=True, error_model="numpy")
def _block_sum(a, start, stop):
    """numpy's sum of at most 128 elements: in order below eight, else eight accumulators."""
    n = stop - start
    if n < 8:
        total = 0.0
        for i in range(start, stop):
            total += a[i]
        return total
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = start + 8
    whole = stop - n % 8
    while i < whole:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for j in range(whole, stop):
        total += a[j]
    return total


@njit(cache=True, error_model="numpy")
def pairwise_sum(a, start, stop):
    """numpy's ``a[start:stop].sum()`` for a float64 vector, the same bits: its pairwise summation (blocks of
    at most 128, halves beyond, split at a multiple of eight). numpy recurses; this walks the same tree with a
    stack (numba's cache crashes on loading a caller of a recursive function)."""
    lows, highs, joins = np.empty(128, np.int64), np.empty(128, np.int64), np.empty(128, np.bool_)
    values = np.empty(128)
    lows[0], highs[0], joins[0] = start, stop, False
    pending, done = 1, 0
    while pending:
        pending -= 1
        lo, hi = lows[pending], highs[pending]
        if joins[pending]:  # both halves summed: the right one is on top
            done -= 1
            values[done - 1] = values[done - 1] + values[done]
        elif hi - lo <= 128:
            values[done] = _block_sum(a, lo, hi)
            done += 1
        else:
            half = (hi - lo) // 2
            half -= half % 8
            joins[pending] = True  # revisited after both halves
            lows[pending + 1], highs[pending + 1], joins[pending + 1] = lo + half, hi, False
            lows[pending + 2], highs[pending + 2], joins[pending + 2] = lo, lo + half, False
            pending += 3
    return values[0]


@njit(cache=True, error_model="numpy")
def standardized(a):
    """``(a - a.mean()) / (a.std() + 1e-8)`` for a float64 vector, with numpy's bits (its mean and population
    std), in one call instead of a dozen numpy operations (PPO's advantages, every minibatch)."""
    n = a.shape[0]
    mean = pairwise_sum(a, 0, n) / n
    centred = np.empty(n)
    for i in range(n):
        d = a[i] - mean
        centred[i] = d * d
    std = np.sqrt(pairwise_sum(centred, 0, n) / n)
    out = np.empty(n)
    for i in range(n):
        out[i] = (a[i] - mean) / (std + 1e-8)
    return out
