"""Why a composition fails: what the constituents disagree on, which task the composed robot fails, what lies
between two skills' weights, and where the robot gets stuck.

:func:`diagnose` runs the composed skill in the compound's test arena (the same trials as an evaluation) and
records every step's state bits, position and the constituents' rewards. From that:

- **conflict rate**: the share of visited states in which the constituents' most likely actions differ,
  weighted by how often the composed robot visits each, and the conflicting states it visits most, named by
  the features that are on;
- **failure share** of each constituent: the share of steps on which its own reward is negative;
- **interpolation barrier**: the compound's reward along the straight line between two constituents' weights
  (lined up by feature name), and how far it sags below the line between its ends;
- **dwell spots**: 5 cm cells where a robot stayed 100 steps or more in a row, drawn on a top view;
- **kind**: complementary, contradictory or disjoint, from how the constituents' preferences relate on the
  visited states (:mod:`lifelong.measure.compound_kinds`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from lifelong.agents.networks import HIDDEN_WEIGHT
from lifelong.arenas import EPuckVectorEnv, load_robot, save_png
from lifelong.arenas.robot_files import DiscreteActions
from lifelong.composition import widen
from lifelong.measure.compound_kinds import CompoundKind, is_continuous, measure_kind, outputs
from lifelong.measure.trials import Policy, TrialDraws, actors_for, evaluate_trials
from lifelong.representation import canonical
from lifelong.rooms.views import Record
from lifelong.tasks import TaskSpec

DWELL_CELL = 0.05
DWELL_STEPS = 100
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class ConflictState(Record):
    """A visited state in which the constituents want different actions."""

    features_on: list[str]
    share: float
    """Of all the composed robot's steps."""
    wanted: dict[str, str]
    """Constituent task -> its most likely action (its name on a discrete robot; ``(v +0.8, w -0.3)``, the
    Gaussian's mean to a tenth, on a continuous one)."""
    chosen: str
    """The composed skill's most likely action."""


@dataclass(frozen=True)
class DwellSpot(Record):
    x: float
    y: float
    steps: int
    """Steps spent there in stays of at least DWELL_STEPS."""


@dataclass(frozen=True)
class Diagnosis(Record):
    """What ``lifelong diagnose`` reports."""

    task: str
    skill: int
    arena: str
    steps: int
    conflict_rate: float
    conflicts: list[ConflictState]
    failure_share: dict[str, float]
    barrier: dict[str, list[float]] = field(default_factory=dict)
    """"A|B" -> the compound's reward per step at ALPHAS along the line from skill A's weights to B's."""
    barrier_height: dict[str, float] = field(default_factory=dict)
    """"A|B" -> how far the reward sags below the straight line between the ends (0: no barrier)."""
    dwell: list[DwellSpot] = field(default_factory=list)
    figure: str | None = None
    kind: CompoundKind | None = None
    """Complementary, contradictory or disjoint, with the shares behind it (lifelong.measure.compound_kinds)."""


def _greedy(policy: Policy, states: np.ndarray, features: Sequence[str]) -> np.ndarray:
    """Most likely action of ``policy`` in each state (rows over ``features``): (n,) action indices for a
    discrete robot, (n, dims) a Gaussian's means for a continuous one, clipped to the action box and rounded to
    tenths, so that two constituents "want the same" when their means agree to a tenth."""
    x, out = outputs(policy, states, features)
    if is_continuous(policy):
        return np.round(np.clip(out, -1.0, 1.0), 1)
    return out.argmax(axis=1)


def _labels(robot: str) -> Callable[[np.ndarray], str]:
    """Names one row of :func:`_greedy` for ``robot``: its action's name (its robot file's, any number of them),
    or ``(v +0.8, w -0.3)`` for continuous actions."""
    actions = load_robot(robot).actions
    if isinstance(actions, DiscreteActions):
        return lambda a: actions.names[int(a)]
    return lambda a: "(" + ", ".join(f"{axis} {value:+.1f}" for axis, value in zip(("v", "w"), np.ravel(a))) + ")"


def _disagree(wanted: np.ndarray) -> np.ndarray:
    """(n,) whether the constituents' most likely actions (stacked (k, n) or (k, n, dims)) differ."""
    differ = wanted != wanted[0]
    return differ.reshape(len(wanted), wanted.shape[1], -1).any(axis=(0, 2))


class Rollout(NamedTuple):
    """What the composed robot did: every step's state bits, each constituent's failing steps, its cells."""

    states: np.ndarray
    """(trials x steps, features) over ``features``."""
    features: tuple[str, ...]
    failing: dict[str, int]
    cells: list[list[tuple[int, int]]]
    env: EPuckVectorEnv


def rollout(task: TaskSpec, policy: Policy, arena, trials: int = 5, steps: int = 2000,
            seed: int = 10_000) -> Rollout:
    """Run ``policy`` for ``trials`` x ``steps`` in ``arena`` (trial i from seed ``seed + i``, as an evaluation)
    and record what :func:`diagnose` reads."""
    starts = [seed + i for i in range(trials)]
    env = EPuckVectorEnv(trials, arena, reward_fn=task.reward_function(), full_state=True)
    parts = {c.name: c.reward_function() for c in task.constituents}
    obs, _ = env.reset(seed=starts)
    for reward in parts.values():
        if hasattr(reward, "reset"):
            reward.reset(np.ones(trials, dtype=bool))
    draws, actor = TrialDraws(starts), actors_for([policy] * trials, env.world)
    visited, failing = [], {name: 0 for name in parts}
    cells: list[list[tuple[int, int]]] = [[] for _ in range(trials)]
    for _ in range(steps):
        obs, *_ = env.step(actor.sample(obs, draws))
        readings = env.last_readings
        visited.append(obs.copy())
        for name, reward in parts.items():
            failing[name] += int((np.asarray(reward(readings)) < 0).sum())
        for i, (x, y) in enumerate(env.world.poses[:, :2]):
            cells[i].append((int(x / DWELL_CELL), int(y / DWELL_CELL)))
    return Rollout(np.concatenate(visited), tuple(env.world.features), failing, cells, env)


def diagnose(task: TaskSpec, composed: Policy, skill_id: int, constituents: dict[str, Policy],
             arena, trials: int = 5, steps: int = 2000, seed: int = 10_000, figure: str | Path | None = None,
             top: int = 5) -> Diagnosis:
    """Run ``composed`` for ``trials`` x ``steps`` in ``arena`` and explain what it does (module docstring)."""
    states, features, failing, cells, env = rollout(task, composed, arena, trials, steps, seed)
    names, label = list(constituents), _labels(task.robot)
    wanted = np.stack([_greedy(constituents[n], states, features) for n in names])
    disagree = _disagree(wanted)
    counts = Counter(tuple(row) for row in states[disagree])
    conflicts = []
    for state, n in counts.most_common(top):
        row = np.array(state)[None, :]
        conflicts.append(ConflictState(
            [f for f, bit in zip(features, state) if bit], n / len(states),
            {name: label(_greedy(constituents[name], row, features)[0]) for name in names},
            label(_greedy(composed, row, features)[0])))
    kind = measure_kind(constituents, states, features)
    dwell = _dwell_spots(cells)
    path = None
    if figure is not None:
        path = str(save_png(env.spec_arena, figure, pose=None, blue=None,
                            caption=[f"{task.name} skill {skill_id}: dwell spots (>= {DWELL_STEPS} steps in a "
                                     f"{DWELL_CELL * 100:.0f} cm cell) over {trials} x {steps} steps"],
                            marks=[(d.x, d.y, d.steps) for d in dwell]))
    return Diagnosis(task.name, skill_id, env.spec_arena.name, len(states), float(disagree.mean()), conflicts,
                     {name: failing[name] / len(states) for name in names}, dwell=dwell, figure=path,
                     kind=kind)


def _dwell_spots(cells: list[list[tuple[int, int]]]) -> list[DwellSpot]:
    totals: Counter = Counter()
    for path in cells:
        run_cell, run = None, 0
        for cell in [*path, None]:
            if cell == run_cell:
                run += 1
                continue
            if run_cell is not None and run >= DWELL_STEPS:
                totals[run_cell] += run
            run_cell, run = cell, 1
    return [DwellSpot((cx + 0.5) * DWELL_CELL, (cy + 0.5) * DWELL_CELL, n) for (cx, cy), n in totals.most_common()]


def interpolation_barrier(task: TaskSpec, a: Policy, b: Policy, arena, trials: int = 5, steps: int = 2000,
                          seed: int = 10_000) -> list[float]:
    """The compound's reward per step at each of ALPHAS along ``(1 − α) θ_a + α θ_b`` (first layers lined up
    by feature name; both must have one hidden width)."""
    if a.actor[HIDDEN_WEIGHT].shape[0] != b.actor[HIDDEN_WEIGHT].shape[0]:
        return []
    features = canonical([*a.features, *b.features])
    wa, wb = widen(a.actor, a.features, features), widen(b.actor, b.features, features)
    policies = [Policy({k: (1 - t) * wa[k] + t * wb[k] for k in wa}, {**a.architecture, "inputs": len(features)},
                       features) for t in ALPHAS]
    seeds = [seed + i for i in range(trials)]
    result = evaluate_trials([p for p in policies for _ in seeds], task.reward_function(), arena, 1, steps, seed,
                             seeds * len(policies))
    per = np.array(result.per_trial)[:, 0].reshape(len(policies), trials).mean(axis=1) / steps
    return per.tolist()


def barrier_height(curve: Sequence[float]) -> float:
    """How far the curve sags below the straight line between its ends (0 when it never does)."""
    if not curve:
        return 0.0
    line = np.linspace(curve[0], curve[-1], len(curve))
    return float(max(0.0, (line - np.asarray(curve)).max()))
