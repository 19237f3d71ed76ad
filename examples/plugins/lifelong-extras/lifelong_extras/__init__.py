"""lifelong-extras: p4 seek the light, p5 explore, p6 follow the wall, and compounds that mix them with the
paper's primitives. Written only against lifelong's public API, as any user's plugin would be.

Load it with ``lifelong --plugin lifelong_extras ...`` (or ``LIFELONG_PLUGINS=lifelong_extras``): importing it
registers its rewards and its arenas (by name: ``Light_Arena``, ``Explore_Arena``, ``Wall_Arena``, the
compounds' test arenas and ``Crowd_Arena``, a benchmark arena). ``tasks/`` holds a task file per task for
``lifelong add-task NAME --from-file``.
"""

from __future__ import annotations

from importlib import resources

import lifelong
from lifelong_extras import rewards

ARENAS = ("Light_Arena", "Explore_Arena", "Wall_Arena", "Light_Obstacles_Arena", "Light_Black_Arena",
          "Wall_Black_Arena", "Crowd_Arena")
"""Crowd_Arena (a light, three blue robots, obstacles) is no task's: `lifelong bench env --arena` times it."""
PRIMITIVES = ("p4", "p5", "p6")
COMPOUNDS = ("C5", "C6", "C7")
"""C5 = p1 AND p4, C6 = p3 AND p6, C7 = p3 AND p4."""

for _reward in (rewards.seek_light, rewards.Explore, rewards.follow_wall):
    lifelong.register_reward(_reward)
for _name in ARENAS:
    lifelong.register_arena(resources.files(__name__).joinpath("arenas", f"{_name}.toml"))


def task_file(name: str):
    """The task file of ``name`` (p4-p6, C5-C7), for ``Library.add_task_file`` or ``lifelong add-task``."""
    return resources.files(__name__).joinpath("tasks", f"{name}.toml")
