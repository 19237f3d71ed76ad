"""Solving a task: a skill that meets a target, for as few training steps as the library allows.

Cheapest first: reuse a stored skill that meets the target; for an AND, compose the constituents' skills (with
the operator the stored evaluations favour for compounds of that size) or take the best constituent as it is;
fine-tune the best of these in increments; learn from scratch in increments only when that fails or there is
nothing to start from. Every skill made is stored with its lineage and every check as an evaluation, so a
second call finds what the first made and spends nothing.

Requests are solved side by side: each round runs one training increment of every unfinished request as one
parallel batch, then checks the new skills (the stream experiment solves its trials this way). A request with a
``tag`` names every skill it makes from it, so a rerun replays the stored steps instead of training again.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np

from lifelong.agents.config import A2CConfig, Budget
from lifelong.agents.learners import robot_defaults
from lifelong.composition import OPERATORS
from lifelong.errors import InputError, plural
from lifelong.measure.trials import RANDOM, evaluate_trials
from lifelong.representation import FULL
from lifelong.rooms.scheduler import TrainJob
from lifelong.rooms.store import CompositionScore, Store
from lifelong.rooms.training import FineTuneRun, FineTuning, Trainer
from lifelong.tasks import TaskSpec

if TYPE_CHECKING:
    from lifelong.rooms.composer import Composer
    from lifelong.rooms.evaluator import Evaluator

Action = Literal["train-constituent", "reuse", "compose", "constituent", "alone", "fine-tune", "scratch"]
"""What a step did; ``constituent``: checked a constituent's own skill on the task, ``alone``: stored that
constituent's network as a skill of the task (method 1 with a one-hot weight), because it beat the composition."""
Strategy = Literal["library", "scratch"]


@dataclass(frozen=True)
class Check:
    """How a skill is judged: ``trials`` x ``episodes`` x ``steps`` on the task's reward from start seeds
    ``seed`` + i, in ``arena`` (default: a compound's test arena, a primitive's scaffold), Gaussian skills
    acting by their mean (``deterministic=False``: drawing as in training)."""

    trials: int = 5
    episodes: int = 2
    steps: int = 2000
    seed: int = 30_000
    arena: str | None = None
    deterministic: bool = True

    def __post_init__(self) -> None:
        for name in ("trials", "episodes", "steps"):
            if getattr(self, name) < 1:
                raise InputError(f"the check's {name} must be at least 1, got {getattr(self, name)}")

    @property
    def seeds(self) -> list[int]:
        return [self.seed + i for i in range(self.trials)]


@dataclass(frozen=True)
class Limits:
    """What one task may cost: training steps in increments of ``increment``, at most ``cap`` in all, of which
    at most ``fine_tune_cap`` (default a quarter of ``cap``) go to fine-tuning a reused or composed start before
    solve gives up on it and learns from scratch. ``config``: the learner of a run from scratch."""

    increment: int = 5_000
    cap: int = 100_000
    fine_tune_cap: int | None = None
    give_up_early: bool = True
    """Give up on a fine-tuned start before the fine-tuning cap when it has stalled: after two increments or
    more, its best check's gain per increment so far, kept up for the increments the cap leaves, would not
    reach the target. False: fine-tune to the cap whatever the curve does (the limit experiment's fine-tuning
    cost)."""
    config: A2CConfig | None = None
    """None: each task's robot's default (:func:`~lifelong.agents.learners.robot_defaults`)."""
    tuning: FineTuning | None = None
    """How a start is fine-tuned; None: its robot's default (``FEW_ROBOTS`` on the e-puck, the skill's own
    settings on another robot)."""

    def __post_init__(self) -> None:
        if self.increment <= 0 or self.cap <= 0:
            raise InputError(f"the increment and the cap must be positive numbers of steps, got increment "
                             f"{self.increment:,} and cap {self.cap:,}")
        if self.increment > self.cap:
            raise InputError(f"the increment ({self.increment:,} steps) is larger than the cap ({self.cap:,}); "
                             "lower --increment or raise --cap")
        if self.fine_tune_cap is not None and not 0 <= self.fine_tune_cap <= self.cap:
            raise InputError(f"the fine-tuning cap must be between 0 and the cap ({self.cap:,}), got "
                             f"{self.fine_tune_cap:,}")

    @property
    def fine_tuning(self) -> int:
        return self.cap // 4 if self.fine_tune_cap is None else self.fine_tune_cap


@dataclass(frozen=True)
class SolveRequest:
    """One task to solve: reach ``target`` (reward per check episode)."""

    task: str
    target: float
    seed: int = 0
    known: Mapping[str, int] | None = None
    """The skills solve may reuse or compose, by task; None: the library's (each constituent's newest trained
    or fine-tuned skill, and every skill of the task itself)."""
    strategy: Strategy = "library"
    """``scratch``: learn from scratch in increments, reusing nothing (the baseline of the stream experiment)."""
    tag: str | None = None


@dataclass(frozen=True)
class SolveStep:
    """One thing solve did: a skill it looked at or made, what that cost and how it scored."""

    action: Action
    skill: int
    steps: int
    """Training steps this step spent: what its run trained (whole rollouts), not the increment."""
    total_steps: int
    """Training steps spent on the task up to and including this step."""
    reward: float
    """Mean reward per check episode."""
    method: str | None = None
    note: str = ""


@dataclass(frozen=True)
class Solution:
    """The outcome of a request: the skill to use and how it was reached."""

    task: str
    skill: int
    met: bool
    target: float
    reward: float
    steps: int
    """Training steps spent (0: reused or composed)."""
    check_steps: int
    """Robot-steps spent evaluating (not training)."""
    history: tuple[SolveStep, ...]
    verdict: str

    def to_dict(self) -> dict:
        return asdict(self)

    def after(self, trained: Sequence[SolveStep]) -> Solution:
        """This solution preceded by the constituents solve trained first: their steps count in ``steps``."""
        return replace(self, history=(*trained, *self.history), steps=self.steps + sum(t.steps for t in trained))


def choose_operator(scores: Sequence[CompositionScore], constituents: int, kind: str = "and",
                    and_reward: str = "mean") -> tuple[str, str]:
    """The operator for an AND (``kind="or"``: an OR) of ``constituents`` skills and why: the one that scored best
    on the most stored compounds of that kind, size and (for an AND) reward. With no evidence, or on a tie:
    and-min for an AND by the min (the operator that composes what that reward asks: every constituent at
    once), the paper's method #1 otherwise. Only operators of representation #1, which solve trains its
    primitives in."""
    per_task: dict[str, dict[str, list[float]]] = {}
    for s in scores:
        op = OPERATORS.get(s.method)
        if (s.constituents == constituents and s.kind == kind and op is not None and op.representation == FULL
                and kind in op.compounds and (kind != "and" or s.and_reward == and_reward)):
            per_task.setdefault(s.task, {}).setdefault(s.method, []).append(s.reward_per_step)
    wins = Counter(max(methods, key=lambda m, ms=methods: np.mean(ms[m])) for methods in per_task.values())
    default, why = (("and-min", "and-min, which composes what an AND by the min asks")
                    if kind == "and" and and_reward == "min" else ("1", "the paper's method #1"))
    if not wins:
        by = " by the min" if kind == "and" and and_reward == "min" else ""
        return default, f"no stored evaluation of a composed {kind.upper()}{by} of {constituents}: {why}"
    best = max(wins, key=lambda m: (wins[m], m == default))
    return best, f"best on {wins[best]} of {plural(len(per_task), 'stored compound')} of {constituents} skills"


@dataclass
class _Attempt:
    request: SolveRequest
    spec: TaskSpec
    history: list[SolveStep] = field(default_factory=list)
    mode: Literal["fine-tune", "scratch"] = "scratch"
    current: int | None = None
    spent: int = 0
    """Steps trained (whole rollouts: not always the increments' sum)."""
    budgeted: int = 0
    """The increments' steps, which the limits count, so that the same increments run whatever they train."""
    fine_tuned: int = 0
    check_steps: int = 0
    verdict: str | None = None
    start_reward: float | None = None
    """The check reward of the start fine-tuning began from (its pace is measured from there)."""
    why_scratch: str = ""
    """Why solve left the fine-tuned start, said on the first step from scratch."""

    @property
    def best(self) -> SolveStep | None:
        """The best skill of the task itself so far (a constituent alone is not one until it is stored as one)."""
        return max((s for s in self.history if s.action not in ("constituent", "train-constituent")),
                   key=lambda s: s.reward, default=None)

    @property
    def met(self) -> bool:
        return self.best is not None and self.best.reward >= self.request.target

    def tag(self, action: str) -> str | None:
        return None if self.request.tag is None else f"{self.request.tag}/{len(self.history)}-{action}"


class Solver:
    """Solves requests side by side on one library (the only writer)."""

    def __init__(self, store: Store, trainer: Trainer, composer: Composer, evaluator: Evaluator, check: Check = Check(),
                 limits: Limits = Limits(), executor: str = "process", workers: int | None = None) -> None:
        self.store, self.trainer, self.composer, self.evaluator = store, trainer, composer, evaluator
        self.catalog = trainer.catalog
        self.check, self.limits, self.executor, self.workers = check, limits, executor, workers
        self._attempts: list[_Attempt] = []
        """The requests of the solve under way (what :meth:`progress` reports on)."""

    # --- judging ------------------------------------------------------------------------------------------

    def rewards(self, task: TaskSpec, skills: Sequence[int | None]) -> list[float]:
        """Each skill's mean reward per check episode on ``task`` (None: the random policy), reusing stored
        checks and storing new ones."""
        return [reward for reward, _ in self._rewards(task, skills)]

    def _rewards(self, task: TaskSpec, skills: Sequence[int | None]) -> list[tuple[float, bool]]:
        """(reward, whether it was evaluated now rather than found stored) of each skill."""
        arena = task.resolve_arena(self.check.arena)
        c, seeds = self.check, self.check.seeds
        out: dict[int, tuple[float, bool]] = {}
        todo: list[int] = []
        for i, skill in enumerate(skills):
            stored = None if skill is None else self.evaluator.stored_evaluation(
                skill, task.name, arena.name, c.episodes, c.steps, seeds, c.deterministic)
            if stored is None:
                todo.append(i)
            else:
                out[i] = float(np.mean(stored)), False
        if todo:
            policies = [RANDOM if skills[i] is None else self.store.policy(skills[i]) for i in todo]
            result = evaluate_trials([p for p in policies for _ in seeds], task.reward_function(), arena,
                                     c.episodes, c.steps, seeds=seeds * len(todo), deterministic=c.deterministic)
            for n, i in enumerate(todo):
                rows = result.per_trial[n * c.trials:(n + 1) * c.trials]
                out[i] = float(np.mean(rows)), True
                if skills[i] is not None:
                    self.evaluator.store_evaluation(skills[i], task.name, arena.name, rows, seeds, c.steps, "check",
                                                    c.deterministic)
        return [out[i] for i in range(len(skills))]

    def _checked(self, found: Sequence[tuple[_Attempt, int]]) -> list[float]:
        """Check each (attempt, skill), batched by task; counts the robot-steps of new checks on each attempt."""
        scores: list[float] = [0.0] * len(found)
        by_task: dict[str, list[int]] = {}
        for n, (a, _) in enumerate(found):
            by_task.setdefault(a.spec.name, []).append(n)
        c = self.check
        for indices in by_task.values():
            task = found[indices[0]][0].spec
            for n, (reward, fresh) in zip(indices, self._rewards(task, [found[n][1] for n in indices])):
                scores[n] = reward
                found[n][0].check_steps += c.trials * c.episodes * c.steps if fresh else 0
        return scores

    # --- solving ------------------------------------------------------------------------------------------

    def solve_task(self, task: str, target: float | None = None, target_reward: float | None = None, seed: int = 0,
                   constituent_budget: Budget = Budget(20, 5000)) -> Solution:
        """A skill of ``task`` that meets the target, as cheaply as the library allows (lifelong.rooms.solve): reuse,
        compose, fine-tune in increments, and learn from scratch only as a last resort.

        ``target`` is a normalized score, (x − random) / (scratch − random), against the best skill of the task
        stored as learned from scratch; ``target_reward`` is a reward per check episode instead. An AND's
        constituents with no skill yet are trained first, ``constituent_budget`` each (as ``compose
        --train-missing`` does); their steps count in the solution's."""
        if (target is None) == (target_reward is None):
            raise InputError("give the target either as a normalized score (--target 0.95) or as a reward per "
                             "check episode (--target-reward R), not both or neither")
        for value, what in ((target, "target"), (target_reward, "target reward")):
            if value is not None and not np.isfinite(value):
                raise InputError(f"the {what} must be a finite number, got {value}")
        if target is not None and not target > 0:
            raise InputError(f"the target must be a positive normalized score (1 = as good as scratch), got {target}")
        spec = self.catalog.task(task)
        if target is not None:
            scratch = self.store.task_skill_ids(spec.name, newest=1_000, origin="trained")
            if not scratch:
                raise InputError(f"a normalized target needs a skill of {spec.name} learned from scratch as its "
                                 f"reference, and there is none; train one (`lifelong train {spec.name}`) or give "
                                 "the target as a reward per episode with --target-reward")
            reference = max(self.rewards(spec, scratch))
            target_reward = reward_at(target, reference, self.rewards(spec, [None])[0])
        trained = self.train_missing(spec, constituent_budget, seed)
        return self.solve([SolveRequest(spec.name, float(target_reward), seed)])[0].after(trained)

    def progress(self, elapsed: float) -> str:
        """What a long command says of the solve under way (a heartbeat's line): the increments trained of the
        most the limits allow, and at that pace the longest it can still take."""
        attempts = self._attempts
        budgeted, cap = sum(a.budgeted for a in attempts), self.limits.cap * len(attempts)
        settled = sum(a.verdict is not None for a in attempts)
        pace = (f", at most about {elapsed / budgeted * (cap - budgeted) / 60:.0f} min left at this pace"
                if 0 < budgeted < cap else "")
        return (f"{budgeted:,} of at most {cap:,} training steps spent{pace}; "
                f"{settled} of {plural(len(attempts), 'task')} settled")

    def solve(self, requests: Sequence[SolveRequest]) -> list[Solution]:
        attempts = [_Attempt(r, self.catalog.task(r.task)) for r in requests]
        self._attempts = attempts
        library = [a for a in attempts if a.request.strategy == "library"]
        self._reuse(library)
        self._compose_all([a for a in library if a.verdict is None and a.spec.compound])
        for a in library:
            if a.verdict is None and a.best is not None:
                a.mode, a.current, a.start_reward = "fine-tune", a.best.skill, a.best.reward
        while True:
            going = [a for a in attempts if a.verdict is None]
            if not going:
                break
            self._round(going)
        return [self._solution(a) for a in attempts]

    def _reuse(self, attempts: Sequence[_Attempt]) -> None:
        """The best stored skill of each attempt's task; done if it meets the target."""
        found = [(a, skill) for a in attempts for skill in self._own_skills(a)]
        best: dict[int, SolveStep] = {}
        for (a, skill), reward in zip(found, self._checked(found)):
            if id(a) not in best or reward > best[id(a)].reward:
                n = sum(1 for b, _ in found if b is a)
                best[id(a)] = SolveStep("reuse", skill, 0, 0, reward, note=f"the best of {plural(n, 'stored skill')}")
        for a in attempts:
            if id(a) in best:
                a.history.append(best[id(a)])
                if a.met:
                    a.verdict = "met by a stored skill, at no training cost"

    def _compose_all(self, attempts: Sequence[_Attempt]) -> None:
        """Compose each compound and check the composition and each constituent alone on it; a constituent that
        beats the composition is stored as a skill of the compound (m1 with a one-hot weight: its own network)."""
        scores = self.store.composition_scores()
        found: list[tuple[_Attempt, int, Action, str | None, str]] = []
        for a in attempts:
            parts = self._constituents(a)
            chosen, why = choose_operator(scores, len(parts), a.spec.kind, a.spec.and_reward)
            skill, method = self._compose(a, parts, chosen)
            if method != chosen:
                why = f"{why}; {chosen} refuses these skills, so m1"
            found.append((a, skill, "compose", method, why))
            found += [(a, skill, "constituent", None, f"{name} alone") for name, skill in parts.items()]
        for (a, skill, action, method, note), reward in zip(found, self._checked([(a, k) for a, k, *_ in found])):
            a.history.append(SolveStep(action, skill, 0, 0, reward, method, note))
        made = []
        for a in attempts:
            top = max(a.history, key=lambda s: s.reward)
            if top.action == "constituent":
                parts = self._constituents(a)
                one_hot = [1.0 if skill == top.skill else 0.0 for skill in parts.values()]
                made.append((a, self._compose(a, parts, "1", one_hot)[0], top.note))
        for (a, skill, note), reward in zip(made, self._checked([(a, k) for a, k, _ in made])):
            a.history.append(SolveStep("alone", skill, 0, 0, reward, None, f"{note}, stored as a skill of "
                                       f"{a.spec.name}"))
        for a in attempts:
            if a.met:
                a.verdict = f"met by {a.best.action} ({a.best.note or a.best.method}), at no training cost"

    def _own_skills(self, a: _Attempt) -> list[int]:
        known = a.request.known
        if known is not None:
            return [known[a.spec.name]] if a.spec.name in known else []
        return self.store.task_skill_ids(a.spec.name)

    def _constituents(self, a: _Attempt) -> dict[str, int]:
        return self.constituents(a.spec, a.request.known)

    def _latest(self, name: str) -> int | None:
        return (self.store.latest_skill_id(name, "fine-tuned", representation=FULL)
                or self.store.latest_skill_id(name, "trained", representation=FULL))

    def train_missing(self, spec: TaskSpec, budget: Budget, seed: int = 0) -> list[SolveStep]:
        """Train each constituent of an AND that has no skill yet, in parallel, as ``compose --train-missing``
        does; one step per skill trained, checked on the constituent's own reward."""
        missing = [name for name in spec.constituent_names if self._latest(name) is None]
        if not missing:
            return []
        skills = self.trainer.train_many(missing, budget, FULL, seed, self.executor, self.workers, self.limits.config)
        trained = [self.store.trained_steps(skill) for skill in skills]
        return [SolveStep("train-constituent", skill, steps, steps, self.rewards(self.catalog.task(name), [skill])[0],
                          note=f"{name} had no skill")
                for name, skill, steps in zip(missing, skills, trained)]

    def constituents(self, spec: TaskSpec, known: Mapping[str, int] | None) -> dict[str, int]:
        """The skill of each constituent of an AND that solve composes from (refused, naming the missing)."""
        out, missing = {}, []
        for name in spec.constituent_names:
            skill = known.get(name) if known is not None else self._latest(name)
            if skill is None:
                missing.append(name)
            else:
                out[name] = skill
        if missing:
            raise InputError(f"{spec.name} needs a skill of {', '.join(missing)} first: `lifelong solve "
                             f"{missing[0]} ...` (or train it), then solve {spec.name}")
        return out

    def _compose(self, a: _Attempt, parts: dict[str, int], method: str,
                 coefficients: Sequence[float] | None = None) -> tuple[int, str]:
        """The composed skill (stored under the attempt's tag) and the operator that made it: m1 where
        ``method`` refuses these constituents."""
        tag = a.tag("compose" if coefficients is None else "constituent")
        found = None if tag is None else self.store.skill_id_by_tag(tag)
        if found is not None:
            return found, self.store.skill_info(found).method
        try:
            skill = self.composer.compose_skills(a.spec.name, list(parts.values()), method, coefficients, tag=tag)
            return skill, method
        except InputError:
            if method == "1":
                raise
            return self.composer.compose_skills(a.spec.name, list(parts.values()), "1", coefficients, tag=tag), "1"

    def _round(self, attempts: Sequence[_Attempt]) -> None:
        """One increment of every attempt still going, trained in parallel, then checked."""
        inc, lim = self.limits.increment, self.limits
        fresh: list[tuple[_Attempt, TrainJob]] = []
        further: list[tuple[_Attempt, TrainJob]] = []
        for a in attempts:
            if a.mode == "fine-tune":
                a.why_scratch = ("" if a.fine_tuned + inc <= lim.fine_tuning and a.budgeted + inc <= lim.cap
                                 else f"fine-tuning reached its cap of {lim.fine_tuning:,} steps")
                a.why_scratch = a.why_scratch or (self._stalled(a) if lim.give_up_early else "")
                if a.why_scratch:
                    a.mode, a.current = "scratch", None
            if a.budgeted + inc > lim.cap:
                reached = a.best.reward if a.best else float("nan")
                a.verdict = (f"stopped at the cap of {lim.cap:,} steps: the best skill reached {reached:.1f} of "
                             f"the target {a.request.target:.1f}")
                continue
            seed = a.request.seed + len(a.history)
            if a.current is None:
                self.catalog.stored(a.spec)  # a built-in task used for the first time is stored
                job = self.trainer.job(a.spec, FULL, Budget(1, inc), a.request.seed, True,
                                       lim.config or robot_defaults(a.spec.robot),
                                            a.tag("scratch"))
                fresh.append((a, job))
            else:
                # learning from scratch goes on with its own learner; only a reused or composed start is fine-tuned
                settings = lim.tuning if a.mode == "fine-tune" else FineTuning()
                run = FineTuneRun(a.current, Budget(1, inc), seed, a.tag(a.mode), settings)
                further.append((a, self.trainer.fine_tune_job(run)))
        made: list[tuple[_Attempt, int]] = []
        for batch, origin in ((fresh, "trained"), (further, "fine-tuned")):
            todo = [(a, j) for a, j in batch if j.tag is None or self.store.skill_id_by_tag(j.tag) is None]
            lineage = [[(a.current, "fine-tuned-from")] for a, _ in todo] if origin == "fine-tuned" else None
            ids = iter(self.trainer.run([j for _, j in todo], self.executor, self.workers, origin, lineage)
                       if todo else [])
            todo_ids = {id(j): next(ids) for _, j in todo}
            made += [(a, todo_ids[id(j)] if id(j) in todo_ids else self.store.skill_id_by_tag(j.tag)) for a, j in batch]
        for (a, skill), reward in zip(made, self._checked(made)):
            trained = self.store.trained_steps(skill)
            a.spent += trained
            a.budgeted += inc
            if a.mode == "fine-tune":
                a.fine_tuned += inc
            a.history.append(SolveStep(a.mode, skill, trained, a.spent, reward, note=a.why_scratch))
            a.current, a.why_scratch = skill, ""
            if reward >= a.request.target:
                a.verdict = f"met after {plural(a.spent, 'training step')} ({a.mode})"

    def _stalled(self, a: _Attempt) -> str:
        """Why ``a``'s fine-tuned start is not worth another increment, or "": at the pace of its best check so
        far (its gain over the start per increment, after two increments or more), the increments the
        fine-tuning cap leaves would not reach the target."""
        tuned = [h.reward for h in a.history if h.action == "fine-tune"]
        if len(tuned) < 2 or a.start_reward is None:
            return ""
        best = max(a.start_reward, *tuned)
        left = min(self.limits.fine_tuning - a.fine_tuned, self.limits.cap - a.budgeted) // self.limits.increment
        reach = best + (best - a.start_reward) / len(tuned) * left
        if reach >= a.request.target:
            return ""
        return (f"the fine-tuned start stalled: at its pace ({len(tuned)} increments) it would reach {reach:.1f} "
                f"of the target {a.request.target:.1f} within the fine-tuning cap")

    def _solution(self, a: _Attempt) -> Solution:
        best = a.best
        return Solution(a.spec.name, best.skill, a.met, a.request.target, best.reward, a.spent, a.check_steps,
                        tuple(a.history), a.verdict or "")


def reward_at(fraction: float, reference: float, random: float) -> float:
    """The reward ``fraction`` of the way from the random policy's to the reference's."""
    return random + fraction * (reference - random)


__all__ = ["Check", "Limits", "SolveRequest", "SolveStep", "Solution", "Solver", "choose_operator",
           "reward_at"]
