"""Which stored evaluations can be normalized, and each task's best skill.

A skill's evaluation is normalized, (x − random) / (scratch − random), where the knowledge base holds both
references on the very same test: the task's newest skill learned from scratch evaluated with the same task,
arena, episodes, steps, seeds and draws, and a random baseline (``evaluate --random``) with the same task,
arena, episodes, steps and seeds. Its 95 % interval is a paired bootstrap over the trials.
"""

from __future__ import annotations

from dataclasses import dataclass

from lifelong.experiments.stats import bootstrap_normalized, over_random
from lifelong.rooms.views import Baseline, LibraryContents, SkillInfo, StoredEvaluation


def test_key(e: StoredEvaluation | Baseline) -> tuple | None:
    """What makes two tests the same test (None: stored before seeds were kept, comparable to nothing)."""
    return None if e.seeds is None else (e.task, e.arena, e.episodes, e.steps, tuple(e.seeds))


@dataclass(frozen=True)
class Score:
    """A normalized score and what it was normalized against."""

    value: float
    interval: tuple[float, float] | None
    """95 % bootstrap interval over trials; None with one trial."""
    scratch_skill: int
    random_mean: float
    scratch_mean: float


@dataclass(frozen=True)
class Best:
    """A task's best skill, and by what it was chosen."""

    skill: int
    evaluation: StoredEvaluation | None
    score: Score | None
    basis: str


class Scores:
    """The references of every stored test, indexed once for the whole site."""

    def __init__(self, contents: LibraryContents) -> None:
        self.trials = contents.trials
        self.random: dict[tuple, Baseline] = {}
        for b in contents.baselines:
            key = test_key(b)
            if key is not None:
                self.random[key] = b
        self.scratch: dict[tuple, tuple[int, list[float], float]] = {}
        for skill in contents.skills:  # oldest first: the newest scratch skill of a test is the one kept
            if skill.origin != "trained":
                continue
            for e, trial_means in zip(skill.evaluations, self.trials[skill.id]):
                key = test_key(e)
                if key is not None and e.task == skill.task:
                    self.scratch[(*key, e.draws)] = (skill.id, trial_means, e.mean)

    def score(self, skill: SkillInfo, index: int) -> Score | None:
        """The normalized score of ``skill``'s ``index``-th stored evaluation, where both references exist."""
        e = skill.evaluations[index]
        key = test_key(e)
        if key is None or key not in self.random or (*key, e.draws) not in self.scratch:
            return None
        baseline = self.random[key]
        scratch_id, scratch_trials, scratch_mean = self.scratch[(*key, e.draws)]
        value = over_random(e.mean, scratch_mean, baseline.mean)
        if value is None:
            return None
        interval = bootstrap_normalized(self.trials[skill.id][index], scratch_trials, baseline.per_trial)
        return Score(value, interval, scratch_id, baseline.mean, scratch_mean)

    def best(self, task: str, test_arena: str, skills: list[SkillInfo]) -> Best | None:
        """The task's skill with the highest normalized score on its own task; without one, the highest reward
        per step of a test on its own task in the test arena; without one, the newest skill."""
        if not skills:
            return None
        scored, tested = [], []
        for k in skills:
            for i, e in enumerate(k.evaluations):
                if e.task != task or e.purpose == "check":
                    continue
                score = self.score(k, i)
                if score is not None:
                    scored.append((score.value, k.id, e, score))
                if e.arena == test_arena:
                    tested.append((e.mean / e.steps, k.id, e))
        if scored:
            value, skill, e, score = max(scored, key=lambda t: (t[0], t[1]))
            return Best(skill, e, score, "the highest normalized score")
        if tested:
            _, skill, e = max(tested, key=lambda t: (t[0], t[1]))
            return Best(skill, e, None, f"the highest reward per step in {test_arena} (no scratch and random "
                                        "baseline on the same test to normalize by)")
        return Best(max(k.id for k in skills), None, None, f"the newest (no test on its own task in {test_arena})")
