"""Evaluation: N trials x E episodes of a policy in an arena, from random starts, on seeds anyone can rerun.

A trial is one robot's run from its own random start (trial i uses seed ``seed + i``); an episode is ``steps``
consecutive steps of it, and its reward is their sum, as in the paper's Table II/III. Trials run side by side in
one batched world, which changes nothing about each trial's numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch

from arenas import ArenaSpec, EPuckVectorEnv, World
from lifelong.agents.networks import NumpyForward, copy_into, from_architecture, stacked_policy_sample
from lifelong.representation import feature_indices
from lifelong.tasks import RewardFunction


class Policy(NamedTuple):
    """An actor network and the features it reads; ``actor=None`` is the uniform random policy."""

    actor: dict[str, torch.Tensor] | None
    architecture: dict | None
    features: tuple[str, ...]


RANDOM = Policy(None, None, ())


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
                    episodes: int = 5, steps: int = 2000, seed: int = 10_000) -> EvalResult:
    """Run ``trials`` independent robots for ``episodes`` x ``steps`` steps, sampling from the policy."""
    return evaluate_trials([policy] * trials, reward_fn, arena, episodes, steps, seed)


def evaluate_trials(policies: Sequence[Policy], reward_fn: RewardFunction, arena: ArenaSpec, episodes: int = 5,
                    steps: int = 2000, seed: int = 10_000) -> EvalResult:
    """Trial ``i`` runs ``policies[i]`` (e.g. the skill trained with seed i) from seed ``seed + i``; all trials
    step together in one batched world. Policies must share architecture and features (or all be random)."""
    trials = len(policies)
    env = EPuckVectorEnv(trials, arena, reward_fn=reward_fn)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    forward = None if policies[0].actor is None else _StackedActors(policies)
    per_trial = np.zeros((trials, episodes))
    for e in range(episodes):
        for _ in range(steps):
            actions = rng.integers(0, 3, trials) if forward is None else forward.sample(obs, rng)
            obs, rewards, *_ = env.step(actions)
            per_trial[:, e] += rewards
    return EvalResult(per_trial.tolist(), [seed + i for i in range(trials)])


def run_trajectory(policy: Policy, arena: ArenaSpec, steps: int = 1500, seed: int = 10_000) -> World:
    """One robot running ``policy`` from seed ``seed``'s start; the world keeps its trajectory."""
    world = World(arena, 1, record_trajectories=True)
    readings = world.reset_all([seed])
    rng = np.random.default_rng(seed)
    forward = None if policy.actor is None else _StackedActors([policy])
    for _ in range(steps):
        actions = rng.integers(0, 3, 1) if forward is None else forward.sample(readings.state, rng)
        readings = world.step(actions)
    return world


class _StackedActors:
    """One actor per robot, evaluated together: (robots, hidden, inputs) weights and batched matmuls."""

    def __init__(self, policies: Sequence[Policy]) -> None:
        if len({(p.features, p.architecture["hidden"]) for p in policies}) != 1:
            raise ValueError("policies evaluated together must share features and architecture")
        self.columns = feature_indices(policies[0].features)
        nets = []
        for p in policies:
            net = from_architecture(p.architecture)
            copy_into(net, p.actor)
            nets.append(NumpyForward(net))
        self.w1 = np.stack([n.w1 for n in nets])
        self.b1 = np.stack([n.b1 for n in nets])
        self.w2 = np.stack([n.w2 for n in nets])
        self.b2 = np.stack([n.b2 for n in nets])

    def sample(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per robot from its own actor (one fused numba kernel)."""
        x = obs[:, self.columns].astype(np.float32)
        actions = np.empty(len(x), np.int64)
        stacked_policy_sample(x, self.w1, self.b1, self.w2, self.b2, rng.random(len(x)), actions)
        return actions
