"""The one registration list: every built-in arena becomes ``lifelong/<Arena>-v0`` in Gymnasium."""

from __future__ import annotations

import gymnasium as gym
from lifelong.arenas.spec import builtin_arena_names

NAMESPACE = "lifelong"
VERSION = 0


def env_id(arena: str) -> str:
    """Gymnasium id of a built-in arena, e.g. ``lifelong/Test_Arena_4-v0``."""
    return f"{NAMESPACE}/{arena}-v{VERSION}"


def register_arenas() -> list[str]:
    """Register every built-in arena (idempotent); returns the ids."""
    ids = []
    for name in builtin_arena_names():
        ident = env_id(name)
        if ident not in gym.registry:
            gym.register(id=ident, entry_point="lifelong.arenas.env:EPuckEnv", kwargs={"arena": name},
                         vector_entry_point="lifelong.arenas.env:EPuckVectorEnv")
        ids.append(ident)
    return ids


def registered_ids() -> list[str]:
    """Every id registered under our namespace (what tests parametrize over)."""
    register_arenas()
    return sorted(i for i in gym.registry if i.startswith(f"{NAMESPACE}/"))
