"""A knowledge base written before sensors became a registry opens, and its skills score as they did then.

``tests/data/kb-2026-12-15.db`` was written by commit 011ec0b with the CLI (tiny budgets): p1 and p3 in both
representations, C1 composed by methods 1 and 2. The scores below are what that commit's ``lifelong evaluate
SKILL --episodes 1 --steps 500 --trials 2`` printed.
"""

import shutil
from pathlib import Path

import pytest

from lifelong import Library

DATABASE = Path(__file__).parents[1] / "data" / "kb-2026-12-15.db"
SCORES = {1: [90.29485270941615, 90.3717130536555], 3: [111.16666666666657, 110.49999999999986],
          4: [62.667637121698334, -10.809081474633562], 5: [90.29485270941615, 90.3717130536555],
          6: [53.94614928694935, 3.9623270791611125]}


@pytest.fixture
def old_library(tmp_path):
    copy = tmp_path / "kb.db"
    shutil.copy(DATABASE, copy)
    return Library(f"sqlite:///{copy}")


@pytest.mark.parametrize("skill", sorted(SCORES))
def test_skills_stored_before_the_sensor_registry_score_the_same(old_library, skill):
    result = old_library.evaluate(skill, episodes=1, steps=500, trials=2)
    assert result.per_trial == pytest.approx(SCORES[skill], abs=1e-9)


def test_old_skills_compose_with_new_ones(old_library):
    skill = old_library.compose("C1", method="2")
    assert old_library.evaluate(skill, episodes=1, steps=200, trials=1).per_trial
