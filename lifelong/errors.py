"""One error hierarchy for the library; the CLI maps it to exit codes (2 bad input, 1 runtime failure)."""

import numbers
import os
import sys
import traceback
from pathlib import Path

TRACEBACK_ENVIRONMENT = "LIFELONG_TRACEBACK"
"""Set (to anything) to let exceptions from user code propagate with their traceback, in the CLI and in
training jobs, instead of being summarised in one line."""

_OURS = tuple(str(Path(__file__).resolve().parents[1] / package) + os.sep for package in ("lifelong", "arenas", "cli"))


class LifelongError(Exception):
    """Base of every error the library raises on purpose."""


class InputError(LifelongError, ValueError):
    """Bad input from the user: the message names what is wrong and how to fix it (exit code 2)."""


class TrainingFailed(LifelongError, RuntimeError):
    """A training run diverged (NaN/inf) or was stopped; no weights are returned (exit code 1)."""


class Interrupted(LifelongError):
    """Training stopped by Ctrl-C; ``checkpoint`` is where it can resume from."""

    def __init__(self, message: str, checkpoint: str | None = None) -> None:
        super().__init__(message)
        self.checkpoint = checkpoint


def positive_integer(name: str, value: object) -> int:
    """``value`` if it is a whole number >= 1 (a count of trials, episodes, steps), else bad input naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise InputError(f"{name} must be a whole number >= 1, got {value!r}")
    if value > MAX_COUNT:
        raise InputError(f"{name} must be at most {MAX_COUNT:,} (what the knowledge base stores), got {value!r}")
    return value


MAX_SEED = 2**31 - 1
"""The largest seed: what every supported database's integer column holds (PostgreSQL's ``integer``), where a
skill keeps the seed it was trained from."""
MAX_COUNT = 2**31 - 1
"""The largest count of steps or episodes a run or an evaluation stores, for the same reason."""


def seed_checked(seed: int) -> int:
    """``seed`` if it is a whole number from 0 to :data:`MAX_SEED`, else bad input (checked before any work: a
    seed too large for the database was refused only when the finished run was stored)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    if seed > MAX_SEED:
        raise InputError(f"a seed is a whole number from 0 to {MAX_SEED:,} (what the knowledge base stores), "
                         f"got {seed!r}")
    return seed


def plural(count: int, noun: str) -> str:
    """``1 trial``, ``2 trials``: counts in messages read as English."""
    return f"{count} {noun}{'' if count == 1 else 's'}"


def raised(exc: BaseException) -> str:
    """``ValueError at my_rewards.py:12: boom``: an exception from user code (a plugin's reward or sensor) in one
    line, placed at the deepest frame of the user's own files; failing that (an installed plugin), the deepest
    frame outside this project; failing that, the deepest frame."""
    frames = traceback.extract_tb(exc.__traceback__) if exc.__traceback__ else []
    not_ours = [f for f in frames if not f.filename.startswith(_OURS) and not f.filename.startswith("<frozen")]
    users = [f for f in not_ours if not f.filename.startswith((sys.prefix, sys.base_prefix))]
    frame = (users or not_ours or frames or [None])[-1]
    where = f" at {frame.filename}:{frame.lineno}" if frame else ""
    message = str(exc).splitlines()[0] if str(exc) else ""
    if isinstance(exc, SyntaxError) and exc.filename:  # the error is in the file being compiled, not a frame
        where, message = f" at {exc.filename}:{exc.lineno}", exc.msg
    return f"{type(exc).__name__}{where}: {message}"
