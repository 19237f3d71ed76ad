"""Skill composition: pure functions from constituent networks to a compound's.

- :mod:`~lifelong.composition.registry`: :class:`Operator`, :data:`OPERATORS`, :func:`register_operator`,
  :func:`compose`, and the records operators exchange (:class:`Constituent` in, :class:`Composed` out).
- :mod:`~lifelong.composition.weights`: the helpers operators share (coefficients, averages, widening by
  feature name, stacking), public for operators of a user's own.
- :mod:`~lifelong.composition.merge`: the paper's methods #1 and #2, task arithmetic, the output ensemble.
- :mod:`~lifelong.composition.value`: operators that use the stored critics (arbitration, and-min), a product
  of experts, weight matching.

Imports run one way, registry ← weights ← merge, value; importing this package registers every built-in
operator.
"""

from lifelong.composition import merge, value  # noqa: F401  (register the built-in operators, in this order)
from lifelong.composition.merge import ensemble, method_1, method_2, task_arithmetic
from lifelong.composition.registry import (
    OPERATORS,
    Composed,
    ComposeFunction,
    Constituent,
    Operator,
    check_requirements,
    compose,
    operator,
    operators_for,
    register_operator,
)
from lifelong.composition.value import confidence, match_hidden_units
from lifelong.composition.weights import checked_coefficients, stack, weighted_average, widen

__all__ = ["OPERATORS", "ComposeFunction", "Composed", "Constituent", "Operator", "check_requirements",
           "checked_coefficients", "compose", "confidence", "ensemble", "match_hidden_units", "method_1", "method_2",
           "operator", "operators_for", "register_operator", "stack", "task_arithmetic", "weighted_average", "widen"]
