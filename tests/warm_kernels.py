"""Compile numba's kernels into their on-disk cache once, before the test workers start.

Why: a fresh clone has no cache, and every process that meets a kernel before some other process has cached it
compiles it again (about 50 s for the e-puck's path, 10 s more for the Burger's). With two test workers and
the CLI's subprocesses starting at once, a clean CI run compiled the same kernels many times over. ``make test``
runs this first, one process for each robot's path, in parallel; the tests then load what it cached.

    python -m tests.warm_kernels epuck|burger
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from lifelong import Budget, Library


def warm(robot: str, db: str) -> None:
    with Library(db) as lib:
        if robot == "epuck":
            lib.train_many(["p1", "p3"], Budget(1, 256), executor="inline")
            c1 = lib.compose("C1", method="1")
            lib.fine_tune(c1, Budget(1, 256))
            lib.compose("C1", method="arbitration")
            lib.evaluate(c1, trials=1, episodes=1, steps=50)
        else:
            (b1,) = lib.train_many(["b1"], Budget(1, 256), executor="inline")
            lib.evaluate(b1, trials=1, episodes=1, steps=50)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as folder:
        warm(sys.argv[1], str(Path(folder) / "warm.db"))
