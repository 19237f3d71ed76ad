"""The shape every built-in reward shares, ``r = P * f * (1 - x) - x * (B + Q * f)`` (the package's docstring
says why): its three constants, apart from the loops that compile them in."""

PROGRESS = 0.25
"""P: reward for a full forward step while the task is satisfied."""
FAILING = 0.25
"""B: cost per step of failing, whatever the action."""
FAILING_FORWARD = 0.75
"""Q: extra cost of a full forward step while failing."""
