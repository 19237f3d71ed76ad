"""The main job behind ``lifelong demo``: the framework's story, measured on one knowledge base.

Train the paper's primitives p1-p3 once, in their scaffolded arenas. For each compound C1-C4, compose a skill from
them (method 1, no training on the compound), fine-tune it briefly, and learn the compound from scratch for
comparison. Test everything in Test_Arena_4 on the same seeds, next to each constituent alone and a random
policy. Count the steps each path spent, and say in a few sentences what the numbers show. Runs are stored under
``demo/<scale>/...`` tags, so a second demo reuses them and only re-tests.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from lifelong.agents.config import Budget
from lifelong.errors import InputError
from lifelong.experiments import COMPOUNDS, PRIMITIVES, SCALES, Scale
from lifelong.library import Library
from lifelong.paths import output_folder
from lifelong.rooms.training import FineTuneRun, TrainRun
from lifelong.rooms.views import EvaluationSummary

TEST_ARENA = "Test_Arena_4"
TEST_SEED = 50_000
"""Test trials start from seeds 50,000, 50,001, ...: never a training seed."""
FINE_TUNE_SHARE = 0.1
"""Fine-tuning budget, as a share of the scratch budget's episodes."""
DEMO_SCALES = {
    "standard": Scale("standard", 50, 20_000, 5, 10, 2_000, n_steps=32),
    **SCALES,
}
"""``standard``: the paper's training budget (50 x 20,000 steps, where composition and fine-tuning behave as in
Table III) with a short test (5 trials x 10 x 2,000 steps), about a minute on 2 cores; ``quick`` and ``paper``
are the experiments' scales (quick's 100,000-step skills make zero-shot composition a lottery)."""
COMPOUND_BAR = 0.8
"""A compound is really compound when its best single constituent scores at most this, normalized."""


@dataclass(frozen=True)
class DemoRow:
    """One compound: every policy's test result on its reward, on the same seeds."""

    task: str
    constituents: list[str]
    scratch: EvaluationSummary
    composed: EvaluationSummary
    fine_tuned: EvaluationSummary
    alone: dict[str, EvaluationSummary]
    random: EvaluationSummary

    def normalized(self, result: EvaluationSummary) -> float | None:
        """(x − random) / (scratch − random): 1 is as good as learning the compound from scratch, 0 random."""
        low, high = self.random.mean_reward_per_episode, self.scratch.mean_reward_per_episode
        return None if high == low else (result.mean_reward_per_episode - low) / (high - low)

    @property
    def best_alone(self) -> str:
        return max(self.alone, key=lambda p: self.alone[p].mean_reward_per_episode)

    @property
    def compound(self) -> bool:
        """Whether no constituent alone does the compound's job (a composition has something to combine)."""
        best = self.normalized(self.alone[self.best_alone])
        return best is not None and best <= COMPOUND_BAR


@dataclass(frozen=True)
class Steps:
    """Training steps (robot-steps) each path spent."""

    primitive: int
    """One primitive's training, done once and kept for every compound built on it."""
    scratch: int
    """One compound learned from scratch."""
    fine_tune: int
    """One composed skill's fine-tuning."""


@dataclass(frozen=True)
class DemoResult:
    scale: str
    trials: int
    test_episodes: int
    test_steps: int
    rows: list[DemoRow]
    steps: Steps
    story: list[str]
    figure: str
    wall_time_s: float


def run_demo(lib: Library, scale: str = "standard", out_dir: str | Path = "out/demo") -> DemoResult:
    """Run the main job; finished work under the demo's tags is reused."""
    if scale not in DEMO_SCALES:
        raise InputError(f"unknown scale {scale!r}: choose one of {', '.join(DEMO_SCALES)}")
    s = DEMO_SCALES[scale]
    output_folder(out_dir, "demo's figure")
    start = time.perf_counter()
    tag = f"demo/{s.name}"
    trained = lib.train_tagged([TrainRun(f"{tag}/{t}", t) for t in (*PRIMITIVES, *COMPOUNDS)], s.budget,
                               config=s.config)
    fine_tune = Budget(max(1, round(FINE_TUNE_SHARE * s.episodes)), s.steps)
    composed, todo = {}, []
    for c in COMPOUNDS:
        composed[c] = lib.skill_id_by_tag(f"{tag}/{c}/m1") or lib.compose_skills(
            c, [trained[f"{tag}/{p}"] for p in lib.task(c).constituent_names], "1", tag=f"{tag}/{c}/m1")
        if lib.skill_id_by_tag(f"{tag}/{c}/m1-fine-tuned") is None:
            todo.append(FineTuneRun(composed[c], fine_tune, 0, f"{tag}/{c}/m1-fine-tuned"))
    lib.fine_tune_many(todo)
    test = {"arena": TEST_ARENA, "trials": s.trials, "episodes": s.test_episodes, "steps": s.test_steps,
            "seed": TEST_SEED}
    rows = []
    for c in COMPOUNDS:
        parts = list(lib.task(c).constituent_names)
        rows.append(DemoRow(
            c, parts, scratch=lib.evaluate(trained[f"{tag}/{c}"], **test), composed=lib.evaluate(composed[c], **test),
            fine_tuned=lib.evaluate(lib.skill_id_by_tag(f"{tag}/{c}/m1-fine-tuned"), **test),
            alone={p: lib.evaluate(trained[f"{tag}/{p}"], task=c, **test) for p in parts},
            random=lib.evaluate_random(c, **test)))
    steps = Steps(s.episodes * s.steps, s.episodes * s.steps, fine_tune.episodes * fine_tune.steps)
    figure = lib.trajectory_png(composed["C4"], TEST_ARENA, Path(out_dir) / "C4_composed.png",
                                steps=min(s.test_steps * 2, 3000), seed=TEST_SEED)
    return DemoResult(s.name, s.trials, s.test_episodes, s.test_steps, rows, steps, story(rows, steps), str(figure),
                      time.perf_counter() - start)


def story(rows: list[DemoRow], steps: Steps) -> list[str]:
    """A few plain sentences on what the measured numbers show (none is written in advance)."""
    compound = [r for r in rows if r.compound]
    others = [r for r in rows if not r.compound]

    def listed(values: dict[str, float | None]) -> str:
        return ", ".join(f"{task} {v:.2f}" for task, v in values.items() if v is not None)

    def mean(values: dict[str, float | None]) -> float:
        known = [v for v in values.values() if v is not None]
        return sum(known) / len(known)

    zero_shot = {r.task: r.normalized(r.composed) for r in compound}
    tuned = {r.task: r.normalized(r.fine_tuned) for r in compound}
    close = [t for t, v in tuned.items() if v is not None and v >= 0.9]
    share = steps.fine_tune / steps.scratch
    lines = [] if not compound else [
        f"Composed without any training on the compound, the skills reach {mean(zero_shot):.2f} of what learning "
        f"each compound from scratch reaches ({listed(zero_shot)}; 1 = as good as scratch, 0 = random)."
        + (" Averaging parameters gives a start, not a finished skill." if mean(zero_shot) < 0.9 else ""),
        f"Fine-tuned for {steps.fine_tune:,} steps ({share:.0%} of scratch's {steps.scratch:,}), they reach "
        f"{mean(tuned):.2f} ({listed(tuned)}); {len(close)} of {len(compound)} reach at least 0.9.",
    ]
    lines += [
        f"Steps: learning the {len(rows)} compounds from scratch took {len(rows) * steps.scratch:,}. The library "
        f"trained the {len(PRIMITIVES)} primitives once ({len(PRIMITIVES) * steps.primitive:,} steps, kept for "
        f"every later compound of them) and fine-tuned with {len(rows) * steps.fine_tune:,}; each further "
        f"compound of these primitives costs {steps.fine_tune:,} steps instead of {steps.scratch:,}.",
    ]
    for r in others:
        best, score = r.best_alone, r.normalized(r.alone[r.best_alone])
        lines.append(f"{r.task} is not really compound here: {best} alone scores "
                     + ("as much as scratch" if score is None else f"{score:.2f} of scratch")
                     + (", so it is left out of the figures above" if compound else "")
                     + (" (following the blue robot across black floor beats avoiding black: docs/results.md)."
                        if r.task == "C2" else "."))
    lines.append(f"One training seed and {rows[0].scratch.trials} test trials per policy: differences under about "
                 "0.1 are noise. `lifelong experiment table3` measures with more seeds and a significance test.")
    return lines
