"""The check that a compound's arena lets its constituents all be done at once: a compound whose skill cannot
earn a constituent's reward there is flagged, naming the constituent and why, and the stream's result says so."""

from __future__ import annotations

from pathlib import Path

import pytest
from lifelong.arenas import load_arena

from lifelong.experiments.doable import SHARE, ConstituentCheck, check_doable
from lifelong.tasks import conjunction, task_from_file
from tests.helpers import small_library

KINDS = Path(__file__).resolve().parents[2] / "lifelong" / "data" / "kinds"
DARK = """name = "Dark_Arena"
description = "Mixed_Test_Arena's walls and floor without its light: nothing here is worth seeking."
size = [2.0, 2.0]

[[black_regions]]
kind = "box"
center = [1.0, 0.3]
size = [0.55, 0.3]

[blue_robot]
"""


def test_a_compound_in_an_arena_where_a_constituent_earns_nothing_is_flagged_naming_it(tmp_path):
    (tmp_path / "Dark_Arena.toml").write_text(DARK)
    dark = load_arena(str(tmp_path / "Dark_Arena.toml"))
    lib = small_library(tmp_path / "kb.db", ("p3",))
    light = task_from_file(KINDS / "seek-light.toml", lib.task)
    lib.add_task(light)
    lib.train_many(["seek-light"], executor="inline")
    p3 = lib.task("p3")
    compound = conjunction("and-min-p3-seek-light", [p3, light], dark, test_arena=dark, and_reward="min")
    skills = {name: lib.store.task_skill_ids(name) for name in ("p3", "seek-light")}
    result = check_doable(compound, [p3, light], skills["p3"], skills, lib.store.policy, [30_000, 30_001, 30_002],
                          1, 200)
    assert not result.ok and result.arena == "Dark_Arena"
    by_task = {c.task: c for c in result.constituents}
    seek = by_task["seek-light"]
    assert seek.floor == seek.own == seek.compound == 0.0 and not seek.done  # no light: the reward is always 0
    assert "seek-light: the compound's scratch skill earns 0.0, not above the random policy's 0.0" in result.why
    assert "nor does seek-light's own skill: 0.0" in result.why
    assert result.to_dict()["ok"] is False and len(result.to_dict()["constituents"]) == 2


@pytest.mark.parametrize("numbers,done,needle", [
    ((-100.0, -10.0, -20.0, 0.01), True, ""),
    ((-100.0, -10.0, -90.0, 0.01), False, f"11% of the way from the random policy's -100.0 to p1's own skill's "
                                          f"-10.0 (at least {SHARE:.0%} counts)"),
    ((-100.0, -10.0, -50.0, 0.30), False, "not significantly above the random policy's -100.0 (p = 0.30)"),
    ((-100.0, -110.0, -120.0, None), False, "not above the random policy's -100.0 (nor does p1's own skill"),
    ((-100.0, -110.0, -50.0, None), True, ""),  # the compound's skill does what p1's own skill does not
])
def test_a_constituent_is_done_when_well_above_its_floor(numbers, done, needle):
    floor, own, compound, p = numbers
    share = (compound - floor) / (own - floor) if own > floor else None
    c = ConstituentCheck("p1", floor, own, compound, share, p)
    assert c.done is done and needle in c.why and (c.why == "") is done
