"""What a stored skill does: its evaluation on a task's reward (stored), the random baseline on the same seeds,
why a composition fails (lifelong.measure.diagnostics), and its figures (training curves, a trajectory)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from lifelong.errors import InputError, positive_integer
from lifelong.measure.trials import RANDOM, EvalResult, evaluate_policy, run_trajectory
from lifelong.paths import png_file
from lifelong.rooms.catalog import Catalog
from lifelong.rooms.store import Store
from lifelong.rooms.views import EvaluationSummary
from lifelong.tasks import TaskSpec
from lifelong.tools import plots

if TYPE_CHECKING:
    from lifelong.arenas.spec import ArenaSpec
    from lifelong.measure.diagnostics import Diagnosis


class Evaluator:
    """Evaluates, diagnoses and draws the skills of one knowledge base."""

    def __init__(self, store: Store, catalog: Catalog) -> None:
        self.store, self.catalog = store, catalog

    def evaluate(self, skill: int | str, task: str | None = None, arena: str | None = None, trials: int = 10,
                 episodes: int = 5, steps: int = 2000, seed: int = 10_000,
                 deterministic: bool = True) -> EvaluationSummary:
        """Evaluate a stored skill (an id, a run tag, or a task name for its newest skill) on ``task``'s reward
        (default: its own task) and store the result.

        Default arena: the task's test arena for a compound, its scaffolded arena for a primitive.
        ``deterministic=False``: a Gaussian skill draws its actions as in training instead of acting by its
        mean (a discrete skill always draws).
        """
        for name, count in (("trials", trials), ("episodes", episodes), ("steps", steps)):
            positive_integer(name, count)
        skill_id = self.catalog.skill(skill)
        policy = self.store.policy(skill_id)
        spec = self.catalog.task(task or self.store.skill_task(skill_id))
        arena_spec = spec.resolve_arena(arena)
        result = evaluate_policy(policy, spec.reward_function(), arena_spec, trials, episodes, steps, seed,
                                 deterministic)
        self.store.add_evaluation(skill_id, spec.name, arena_spec.name, result.per_trial, result.seeds, steps,
                                  deterministic=deterministic)
        return _summary(spec.name, skill_id, arena_spec.name, result, episodes)

    def evaluate_random(self, task: str, arena: str | None = None, trials: int = 10, episodes: int = 5,
                        steps: int = 2000, seed: int = 10_000) -> EvaluationSummary:
        """The uniform random policy on the same seeds: a baseline, kept once per setting, so that a skill
        tested on these seeds gets a normalized score (``report --html``)."""
        for name, count in (("trials", trials), ("episodes", episodes), ("steps", steps)):
            positive_integer(name, count)
        spec = self.catalog.task(task)
        arena_spec = spec.resolve_arena(arena)
        result = evaluate_policy(RANDOM, spec.reward_function(), arena_spec, trials, episodes, steps, seed)
        self.store.add_baseline(spec.name, arena_spec.name, result.per_trial, result.seeds, steps)
        return _summary(task, None, arena_spec.name, result, episodes)

    def stored_evaluation(self, skill_id: int | None, task: str, arena: str, episodes: int, steps: int,
                          seeds: list[int], deterministic: bool = True) -> list[list[float]] | None:
        """Per-trial rewards of an evaluation already stored with exactly these settings."""
        if skill_id is None:
            return None
        return self.store.stored_evaluation(skill_id, task, arena, episodes, steps, seeds, deterministic)

    def store_evaluation(self, skill_id: int, task: str, arena: str, per_trial: list[list[float]],
                         seeds: list[int], steps: int, purpose: str = "test", deterministic: bool = True) -> None:
        self.store.add_evaluation(skill_id, task, arena, per_trial, seeds, steps, purpose, deterministic)

    def plot_curves(self, skill_ids: Sequence[int], path: str | Path) -> Path:
        """The skills' training curves as PNG: one mean ± std band per task (skills of different tasks are
        never averaged together)."""
        path = png_file(path)
        if not skill_ids:
            raise InputError("name at least one trained skill whose curve to plot")
        groups: dict[str, list[list[float]]] = {}
        for skill in skill_ids:
            curve = self.store.training_curve(skill)
            if not curve:
                raise InputError(f"skill {skill} has no training curve (it was composed, not trained)")
            groups.setdefault(self.store.skill_task(skill), []).append(curve)
        for task, curves in groups.items():
            if len({len(c) for c in curves}) != 1:
                raise InputError(f"the {task} skills' training curves have different lengths "
                                 f"({', '.join(str(len(c)) for c in curves)} episodes); plot them apart")
        return plots.curves_png(groups, f"skills {', '.join(map(str, skill_ids))}", path)

    def diagnose(self, task: str, skill_id: int | None = None, arena: str | None = None, trials: int = 5,
                 steps: int = 2000, seed: int = 10_000, figure: str | Path | None = None) -> Diagnosis:
        """Why a composition of ``task`` fails (lifelong.measure.diagnostics): its conflicts, each constituent's failure
        share, the interpolation barrier between each pair of constituents and the dwell spots, for ``skill_id``
        (default: the task's newest composed skill) and the constituent skills it was built from."""
        from lifelong.measure.diagnostics import barrier_height, diagnose, interpolation_barrier

        positive_integer("trials", trials)
        positive_integer("steps", steps)
        figure = png_file(figure) if figure is not None else None
        spec = self.catalog.task(task)
        if not spec.compound:
            raise InputError(f"task {task!r} is a primitive; diagnose explains a compound's composition")
        if skill_id is None:
            skill_id = self.store.latest_skill_id(task, origin="composed")
            if skill_id is None:
                raise InputError(f"task {task} has no composed skill yet: `lifelong compose {task}` first, or name "
                                 "one with --skill")
        elif self.store.skill_task(skill_id) != task:
            raise InputError(f"skill {skill_id} is a skill of {self.store.skill_task(skill_id)}, not of {task}")
        parts = self.constituent_skills(skill_id, spec)
        arena_spec = spec.resolve_arena(arena)
        policies = {name: self.store.policy(i) for name, i in parts.items()}
        composed = self.store.policy(skill_id)
        result = diagnose(spec, composed, skill_id, policies, arena_spec, trials, steps, seed, figure)
        names = list(policies)
        curves = {f"{a}|{b}": interpolation_barrier(spec, policies[a], policies[b], arena_spec, trials, steps, seed)
                  for i, a in enumerate(names) for b in names[i + 1:]}
        if result.kind is not None:
            self.store.set_measured_kind(task, {**result.kind.to_dict(), "skill": skill_id, "arena": result.arena})
        return replace(result, barrier=curves, barrier_height={k: barrier_height(v) for k, v in curves.items()})

    def constituent_skills(self, skill_id: int, spec: TaskSpec) -> dict[str, int]:
        """The constituent skills a skill was composed from (through any fine-tuning); for a skill learned from
        scratch, each constituent's newest trained skill."""
        parts = self.store.constituent_skills(skill_id)
        if parts is not None:
            return parts
        out = {}
        for name in spec.constituent_names:
            found = self.store.latest_skill_id(name, origin="trained")
            if found is None:
                raise InputError(f"{name} has no trained skill to compare with; train it first")
            out[name] = found
        return out

    def trajectory_png(self, skill_id: int, arena: str | None, path: str | Path, steps: int = 1500,
                       seed: int = 10_000) -> Path:
        """Run a skill once from a random start and save its trajectory over the arena (like Fig. 10)."""
        spec = self.catalog.task(self.store.skill_task(skill_id))
        return self.trajectory_in(skill_id, spec, spec.resolve_arena(arena), path, steps, seed)

    def trajectory_in(self, skill_id: int, spec: TaskSpec, arena_spec: ArenaSpec, path: str | Path,
                      steps: int = 1500, seed: int = 10_000) -> Path:
        """:meth:`trajectory_png` in an arena already loaded (a task's test arena as stored, which a plugin's
        arena file may no longer name)."""
        path = png_file(path)
        policy = self.store.policy(skill_id)
        # the same start and draws as a one-trial evaluation from this seed, so its reward is this path's
        reward = evaluate_policy(policy, spec.reward_function(), arena_spec, 1, 1, steps, seed).mean
        info = self.store.skill_info(skill_id)
        origin = f"composed by method {info.method}" if info.method else info.origin
        caption = [f"skill {skill_id}: {spec.name} v{info.version}, {origin}",
                   f"{arena_spec.name}, seed {seed}, {steps:,} steps: reward {reward:.1f} on {spec.name}'s reward"]
        return plots.trajectory_png(run_trajectory(policy, arena_spec, steps, seed), path, caption)


def _summary(task: str, skill: int | None, arena: str, result: EvalResult, episodes: int) -> EvaluationSummary:
    return EvaluationSummary(task, skill, arena, len(result.per_trial), episodes, result.mean, result.std,
                             result.trial_means.tolist())
