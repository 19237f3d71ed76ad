"""The e-puck's built-in tasks: the paper's Table I (its profile, ``profiles/data/e-puck.toml``, names them)."""

from __future__ import annotations

import functools

from lifelong import rewards
from lifelong.tasks import TaskSpec, conjunction, primitive


def paper_tasks() -> dict[str, TaskSpec]:
    """p1-p3 with their scaffolds, C1-C4 with the test arenas they train in (a fresh mapping each call)."""
    return dict(_paper_specs())


@functools.cache
def _paper_specs() -> dict[str, TaskSpec]:
    """Built once per process (about 20 ms: it loads seven arenas and probes three rewards); the specs are
    frozen, and callers get a copy of the mapping."""
    ir = ["pFR", "pRD", "pR", "pRR", "pRL", "pL", "pLD", "pFL"]
    p1 = primitive("p1", rewards.avoid_obstacles, ir, "Training_Arena_1", description="Avoid obstacles")
    p2 = primitive("p2", rewards.follow_blue, ["c"], "Training_Arena_2",
                   description="Follow the randomly moving blue robot")
    p3 = primitive("p3", rewards.avoid_black, ["gL", "gC", "gR"], "Training_Arena_3",
                   description="Avoid the black regions on the floor")
    return {
        "p1": p1, "p2": p2, "p3": p3,
        "C1": conjunction("C1", [p1, p3], "Test_Arena_1"),
        "C2": conjunction("C2", [p2, p3], "Test_Arena_2"),
        "C3": conjunction("C3", [p1, p2], "Test_Arena_3"),
        "C4": conjunction("C4", [p1, p2, p3], "Test_Arena_4"),
    }
