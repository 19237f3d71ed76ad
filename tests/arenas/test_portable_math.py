"""The simulator's and the learner's elementary functions (fdlibm's, in plain arithmetic) against the C
library's: within 1 ulp (asin, built from atan2, and tanh, within 2), special values as IEEE 754 has them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from lifelong.numerics import portable_math as pm


def ulps(ours: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(ours - reference) / np.spacing(np.maximum(np.abs(reference), 1e-300))))


RNG = np.random.default_rng(7)


@pytest.mark.parametrize(("ours", "reference", "arguments", "bound"), [
    (pm.exp_array, np.exp, RNG.uniform(-745, 709, 100_000), 1),
    (pm.exp_array, np.exp, RNG.uniform(-3, 3, 100_000), 1),
    (pm.log_array, np.log, np.exp(RNG.uniform(-740, 709, 100_000)), 1),
    (pm.log_array, np.log, RNG.uniform(0.5, 2.0, 100_000), 1),
    (pm.log_array, np.log, np.array([5e-324, 1e-310, 2.2250738585072014e-308, 0.5, 1.0, 2.0, 1.4142135623730951]), 1),
    (pm.sin_array, np.sin, RNG.uniform(-1000, 1000, 100_000), 1),
    (pm.sin_array, np.sin, RNG.uniform(-4, 4, 100_000), 1),
    (pm.cos_array, np.cos, RNG.uniform(-1000, 1000, 100_000), 1),
    (pm.cos_array, np.cos, RNG.uniform(-4, 4, 100_000), 1),
    (pm.tanh_array, np.tanh, RNG.uniform(-25, 25, 100_000), 2),
    (pm.tanh_array, np.tanh, RNG.uniform(-0.7, 0.7, 100_000), 2),
])
def test_each_function_is_within_an_ulp_of_the_c_librarys(ours, reference, arguments, bound):
    assert ulps(ours(arguments), reference(arguments)) <= bound


def test_atan2_hypot_and_asin():
    y, x = RNG.uniform(-5, 5, 100_000), RNG.uniform(-5, 5, 100_000)
    assert ulps(pm.atan2_array(y, x), np.arctan2(y, x)) <= 1
    assert ulps(pm.hypot_array(y, x), np.hypot(y, x)) <= 1

    @njit
    def asin(values):
        return np.array([pm.asin(v) for v in values])

    s = RNG.uniform(-1, 1, 100_000)
    assert ulps(asin(s), np.arcsin(s)) <= 2


def test_special_values():
    assert pm.atan2(0.0, -1.0) == math.pi and pm.atan2(-0.0, -1.0) == -math.pi
    assert pm.atan2(1.0, 0.0) == math.pi / 2 and pm.atan2(0.0, 0.0) == 0.0
    assert pm.exp(0.0) == 1.0 and pm.exp(1000.0) == math.inf and pm.exp(-1000.0) == 0.0
    assert pm.log(1.0) == 0.0 and pm.log(0.0) == -math.inf and math.isnan(pm.log(-1.0))
    assert pm.sin(0.0) == 0.0 and pm.cos(0.0) == 1.0 and math.isnan(pm.sin(math.inf))
    assert pm.power(0.999, 0) == 1.0 and pm.power(2.0, 10) == 1024.0 and pm.power(0.9, 3) == 0.9 * 0.9 * 0.9


def test_box_muller_draws_are_standard_normal():
    z = pm.standard_normal(np.random.default_rng(0), (200_001,))
    assert z.shape == (200_001,) and abs(z.mean()) < 0.01 and abs(z.std() - 1.0) < 0.01
