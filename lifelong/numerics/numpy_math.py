"""Portable elementary functions that need no numba: IEEE-exact numpy, the same bits on every CPU. Reading an
arena (its geometry check) uses them, so that a command which only reads files loads no compiler."""

from __future__ import annotations

import numpy as np


def hypot_array(x, y) -> np.ndarray:
    """:func:`hypot` elementwise, in numpy: IEEE products, a sum and a correctly rounded square root give the
    same bits on every CPU without a numba ufunc, whose build (the first in a process starts numba's compiler,
    about 0.6 s) every command that checks an arena's geometry paid, ``lifelong report`` too."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    return np.sqrt(x * x + y * y)
