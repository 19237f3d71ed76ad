"""Evaluation: N trials x E episodes of a policy in an arena, from random starts, on seeds anyone can rerun.

A trial is one robot's run from its own random start (trial i uses seed ``seed + i``); an episode is ``steps``
consecutive steps of it, and its reward is their sum, as in the paper's Table II/III. Trials run side by side in
one batched world, and a trial depends only on its policy and its seed: its start and its world come from the
seed, and so do its action draws (:class:`TrialDraws`). The same trial scores the same alone, in any batch, at
any position, and under ``lifelong evaluate`` as in an experiment's tables, so a test phase can be split across
processes freely.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from lifelong.agents.networks import NumpyForward, categorical_draw, numpy_actor, stacked_policy_sample
from lifelong.agents.passes import StackedLeaky
from lifelong.agents.spec import LOG_STD, NetworkSpec
from lifelong.arenas import ArenaSpec, World
from lifelong.arenas.robot_world import make_world
from lifelong.errors import InputError, positive_integer, seed_checked
from lifelong.measure.policy import DRAWN, DRAWS, RANDOM, Policy, by_mean, draws_label  # noqa: F401  (theirs before)
from lifelong.numerics import portable_math as pm
from lifelong.representation import canonical, feature_indices
from lifelong.tasks import RewardFunction


class TrialDraws:
    """The uniforms behind every trial's action draws: trial ``i``'s come from its own stream, keyed by its
    start seed alone, so its actions do not depend on which trials share its batch.

    It stands in for a ``numpy.random.Generator`` (``random(n)``, one uniform per trial per call), drawing each
    stream in blocks so the per-step cost stays one array lookup. Gaussian noise (:meth:`normal`) comes from a
    second stream per trial, so drawing it leaves the first, the random policy's, as it was.
    """

    BLOCK = 1024

    def __init__(self, seeds: Sequence[int], stream: int = 0) -> None:
        keys = [[int(s), 0xD4A5] + ([stream] if stream else []) for s in seeds]
        self._seeds, self._stream = list(seeds), stream
        self._streams = [np.random.Generator(np.random.Philox(np.random.SeedSequence(k))) for k in keys]
        self._block = np.empty((0, len(seeds)))
        self._next = 0
        self._noise: TrialDraws | None = None

    def random(self, n: int) -> np.ndarray:
        """The next uniform of each of the ``n`` trials' streams."""
        if n != len(self._streams):
            raise ValueError(f"asked for {n} draws for {len(self._streams)} trials")
        if self._next == len(self._block):
            self._block = np.stack([s.random(self.BLOCK) for s in self._streams], axis=1)
            self._next = 0
        self._next += 1
        return self._block[self._next - 1]

    def normal(self, n: int) -> np.ndarray:
        """The next N(0, 1) draw of each trial, by Box-Muller from two uniforms of its second stream (the
        portable functions: numpy's normal sampler calls the C library's log on its slow path)."""
        if self._noise is None:
            self._noise = TrialDraws(self._seeds, self._stream + 1)
        u1, u2 = self._noise.random(n), self._noise.random(n)
        return np.sqrt(-2.0 * pm.log_array(1.0 - u1)) * pm.cos_array(2.0 * np.pi * u2)  # 1 - u1 > 0


class EvalResult(NamedTuple):
    per_trial: list[list[float]]
    """Reward of every episode of every trial."""
    seeds: list[int]

    @property
    def trial_means(self) -> np.ndarray:
        return np.array([np.mean(t) for t in self.per_trial])

    @property
    def mean(self) -> float:
        return float(self.trial_means.mean())

    @property
    def std(self) -> float:
        return float(self.trial_means.std())


def evaluate_policy(policy: Policy, reward_fn: RewardFunction, arena: ArenaSpec, trials: int = 10,
                    episodes: int = 5, steps: int = 2000, seed: int = 10_000,
                    deterministic: bool = True) -> EvalResult:
    """Run ``trials`` independent robots for ``episodes`` x ``steps`` steps, sampling from the policy
    (a Gaussian skill acts by its mean, or with ``deterministic=False`` draws as in training)."""
    for name, value in (("trials", trials), ("episodes", episodes), ("steps", steps)):
        positive_integer(name, value)
    return evaluate_trials([policy] * trials, reward_fn, arena, episodes, steps, seed_checked(seed),
                           deterministic=deterministic)


def evaluate_trials(policies: Sequence[Policy], reward_fn: RewardFunction, arena: ArenaSpec, episodes: int = 5,
                    steps: int = 2000, seed: int = 10_000, seeds: Sequence[int] | None = None,
                    deterministic: bool = True) -> EvalResult:
    """Trial ``i`` runs ``policies[i]`` (e.g. the skill trained with seed i) from start seed ``seeds[i]``
    (default ``seed + i``); all trials step together in one batched world, so evaluating many policies at once
    costs little more than one. Policies may mix representations, hidden widths and the random policy.
    ``deterministic=False``: Gaussian skills draw their actions as in training (:class:`GaussianActors`)."""
    starts = list(seeds) if seeds is not None else [seed + i for i in range(len(policies))]
    per_trial = score_trials(policies, [reward_fn], arena, episodes, steps, starts, deterministic)[0]
    return EvalResult(per_trial.tolist(), starts)


def score_trials(policies: Sequence[Policy], reward_fns: Sequence[RewardFunction], arena: ArenaSpec,
                 episodes: int, steps: int, seeds: Sequence[int], deterministic: bool = True) -> np.ndarray:
    """Per-episode rewards of trial ``i`` (``policies[i]`` from start seed ``seeds[i]``) under every reward,
    shape (rewards, trials, episodes). A trial's robot moves the same whatever it is scored on, so one run
    scores it on several tasks' rewards (a primitive alone on each compound it belongs to)."""
    trials = len(policies)
    world = make_world(arena, trials)
    readings = world.reset_all(list(seeds))
    for fn in reward_fns:  # what an environment does for a reward with memory
        reset = getattr(fn, "reset", None)
        if callable(reset):
            reset(np.ones(trials, dtype=bool))
    draws = TrialDraws(seeds)
    forward = actors_for(policies, world, deterministic)
    per_trial = np.zeros((len(reward_fns), trials, episodes))
    for e in range(episodes):
        for _ in range(steps):
            readings = world.step(forward.sample(readings.state, draws))
            for r, fn in enumerate(reward_fns):
                per_trial[r, :, e] += np.asarray(fn(readings), dtype=np.float64)
    if not np.isfinite(per_trial).all():
        raise InputError("the task's reward returned NaN or inf during evaluation; nothing was stored. A reward "
                         "must return finite numbers for every reading (check divisions and logarithms)")
    return per_trial


def run_trajectory(policy: Policy, arena: ArenaSpec, steps: int = 1500, seed: int = 10_000) -> World:
    """One robot running ``policy`` from seed ``seed``'s start, drawing its actions as an evaluation trial with
    that seed does; the world keeps its trajectory."""
    world = make_world(arena, 1, record_trajectories=True)
    readings = world.reset_all([seed])
    draws = TrialDraws([seed])
    forward = actors_for([policy], world)
    for _ in range(steps):
        readings = world.step(forward.sample(readings.state, draws))
    return world


def actors_for(policies: Sequence[Policy], world: World, deterministic: bool = True
               ) -> StackedActors | GaussianActors:
    """What draws the trials' actions in ``world``: the fused categorical kernel, or, for a robot with continuous
    actions, the Gaussian skills' means (``deterministic=False``: draws around them). A skill of another robot
    than the world's is refused."""
    robot = world.robot.name
    for p in policies:
        if p.actor is not None and p.robot is not None and p.robot != robot:
            raise InputError(f"a skill of the {p.robot} cannot act in an arena of the {robot} "
                             f"({world.spec.name}): evaluate it in an arena of its own robot")
    space = world.single_action_space
    if isinstance(space, spaces.Box):  # continuous (v, w)
        return GaussianActors(policies, world.features, space.shape[0], deterministic)
    return StackedActors(policies, world.features)


class GaussianActors:
    """Skills with a Gaussian head act by their mean (the policy's mode, as Stable-Baselines3 evaluates with
    ``deterministic=True``), or with ``deterministic=False`` draw ``mean + std * N(0, 1)`` as in training, the
    normals from the trial's second stream (:meth:`TrialDraws.normal`); the random policy draws each action
    dimension uniformly in [-1, 1] from its first. LeakyReLU skills of one shape run in one stacked kernel
    whatever their number (a test phase has hundreds: one numpy pass each cost six times the world's step); any
    other runs one forward pass for the trials that share it."""

    def __init__(self, policies: Sequence[Policy], available: Sequence[str], dim: int,
                 deterministic: bool = True) -> None:
        self.dim = dim
        self.std = None if deterministic else np.zeros((len(policies), dim))
        """Each trial's action standard deviations where actions are drawn; the random policy's rows are 0, so
        its uniform actions get no noise."""
        forwards: dict[int, NumpyForward] = {}
        stackable: dict[tuple, list[tuple[int, NumpyForward, list[int]]]] = {}
        others: dict[int, tuple[NumpyForward, list[int], list[int]]] = {}
        for i, p in enumerate(policies):
            if p.actor is None:
                continue
            if NetworkSpec.from_dict(p.architecture, "gaussian").head.kind != "gaussian":
                raise InputError("a skill with discrete actions cannot drive a robot whose actions are continuous; "
                                 "evaluate it in an arena of its own robot")
            key = id(p.actor)
            if key not in forwards:
                forwards[key] = numpy_actor(p.architecture, p.actor)
            forward, columns = forwards[key], feature_indices(p.features, available)
            if self.std is not None:
                self.std[i] = pm.exp_array(np.asarray(p.actor[LOG_STD], np.float64))
            if forward.leaky_layers is not None:
                shape = tuple(w.shape for w in forward.leaky_layers[0])
                stackable.setdefault(shape, []).append((i, forward, columns))
            else:
                others.setdefault(key, (forward, columns, []))[2].append(i)
        self.stacks = [StackedLeaky([f.leaky_layers for _, f, _ in rows], np.array([i for i, _, _ in rows]),
                                    np.array([c for _, _, c in rows])) for rows in stackable.values()]
        self.groups = [(forward, columns, np.array(rows)) for forward, columns, rows in others.values()]

    def sample(self, obs: np.ndarray, rng: np.random.Generator | TrialDraws) -> np.ndarray:
        n = len(obs)
        actions = np.stack([rng.random(n) for _ in range(self.dim)], axis=1) * 2.0 - 1.0
        if self.std is not None:  # every trial draws its noise, so its streams do not depend on its batch
            normal = (np.stack([rng.normal(n) for _ in range(self.dim)], axis=1) if isinstance(rng, TrialDraws)
                      else pm.standard_normal(rng, (n, self.dim)))
        for stack in self.stacks:
            stack(obs, actions)
        for forward, columns, rows in self.groups:
            actions[rows] = forward(obs[rows][:, columns].astype(np.float32))
        if self.std is not None:
            actions += self.std * normal
        return actions


class StackedActors:
    """One actor per robot, evaluated together in one fused numba kernel.

    Every actor is widened exactly to the union of the features and stored at the widest hidden layer: zero
    weights for the inputs it does not read, zero units past its own width, which the kernel skips (each row
    runs its own width). The random policy is the all-zero actor of width 0 (uniform logits); a batch of random
    policies skips the forward pass.
    """

    def __init__(self, policies: Sequence[Policy], available: Sequence[str] | None = None) -> None:
        """``available``: the columns of the states :meth:`sample` gets (a world's ``features``; default every
        registered feature)."""
        nets = [p for p in policies if p.actor is not None]
        self.all_random = not nets
        features = canonical(f for p in nets for f in p.features)
        self.columns = feature_indices(features, available)
        for p in nets:
            if NetworkSpec.from_dict(p.architecture, "categorical").head.kind != "categorical":
                raise InputError("a skill with continuous actions (a Gaussian head) cannot act in the e-puck's "
                                 "arenas, whose actions are discrete; evaluate it in an environment of its own robot")
        self.general = [(i, numpy_actor(p.architecture, p.actor), [features.index(f) for f in p.features])
                        for i, p in enumerate(policies) if p.actor is not None and not _paper_network(p)]
        """Rows whose actor is not the paper's one-hidden-layer network: a numpy forward each, drawn alike."""
        fused = [p for p in nets if _paper_network(p)]
        hidden = max((p.architecture["hidden"] for p in fused), default=1)
        n, outputs = len(policies), max((p.architecture["outputs"] for p in fused), default=3)
        self.w1t = np.zeros((n, len(features), hidden), np.float32)  # transposed: see stacked_policy_sample
        self.b1 = np.zeros((n, hidden), np.float32)
        self.w2 = np.zeros((n, outputs, hidden), np.float32)
        self.b2 = np.zeros((n, outputs), np.float32)
        self.widths = np.zeros(n, np.int64)  # the random policy's 0: its logits are its zero biases
        for i, p in enumerate(policies):
            if p.actor is None or not _paper_network(p):
                continue
            f = numpy_actor(p.architecture, p.actor)
            h = f.w1.shape[0]
            self.w1t[i][[features.index(name) for name in p.features], :h] = f.w1.T
            self.b1[i, :h] = f.b1
            self.w2[i, :, :h] = f.w2
            self.b2[i] = f.b2
            self.widths[i] = h

    def sample(self, obs: np.ndarray, rng: np.random.Generator | TrialDraws) -> np.ndarray:
        """One action per robot from its own actor, robot i's drawn with ``rng.random(n)[i]``."""
        u = rng.random(len(obs))
        if self.all_random:  # what the kernel draws for an all-zero actor, without the forward pass
            return np.minimum((u * 3).astype(np.int64), 2)
        x = obs[:, self.columns].astype(np.float32)
        actions = np.empty(len(x), np.int64)
        stacked_policy_sample(x, self.w1t, self.b1, self.w2, self.b2, self.widths, u, actions)
        for i, forward, columns in self.general:
            actions[i] = categorical_draw(forward(x[i:i + 1, columns]), u[i:i + 1])[0]
        return actions


def _paper_network(policy: Policy) -> bool:
    """Whether the fused kernel runs this actor: the paper's form, one LeakyReLU hidden layer."""
    return policy.architecture.get("type") == "mlp-leakyrelu"

