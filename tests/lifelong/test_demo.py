from lifelong.rooms.views import EvaluationSummary
from lifelong.tools.demo import DemoRow, Steps, story


def result(mean: float) -> EvaluationSummary:
    return EvaluationSummary("C", 1, "Test_Arena_4", 5, 10, mean, 1.0, [mean] * 5)


def row(task: str, composed: float, tuned: float, alone: float) -> DemoRow:
    # random scores 0 and scratch 100, so a raw score / 100 is the normalized one
    return DemoRow(task, ["pa", "pb"], result(100), result(composed), result(tuned),
                   {"pa": result(alone), "pb": result(-50)}, result(0))


def test_the_story_is_told_from_the_numbers():
    rows = [row("C1", 60, 95, 50), row("C3", 40, 85, -10), row("C2", 70, 110, 190)]
    lines = story(rows, Steps(1000, 1000, 100))
    assert lines[0].startswith("Composed without any training on the compound, the skills reach 0.50")
    assert "(C1 0.60, C3 0.40;" in lines[0] and "a start, not a finished skill" in lines[0]
    assert "Fine-tuned for 100 steps (10% of scratch's 1,000), they reach 0.90 (C1 0.95, C3 0.85); 1 of 2" in lines[1]
    assert "from scratch took 3,000" in lines[2] and "instead of 1,000" in lines[2]
    assert lines[3].startswith("C2 is not really compound here: pa alone scores 1.90 of scratch")
    assert not rows[2].compound and rows[0].compound and rows[0].best_alone == "pa"


def test_a_story_with_no_real_compound_says_so_without_failing():
    lines = story([row("C1", 60, 95, 150)], Steps(1000, 1000, 100))
    assert lines[0].startswith("Steps:") and "C1 is not really compound here" in lines[1]
