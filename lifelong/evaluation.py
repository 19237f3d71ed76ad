"""Evaluation: N trials x E episodes of a policy in an arena, from random starts, on seeds anyone can rerun.

A trial is one robot's run from its own random start (trial i uses seed ``seed + i``); an episode is ``steps``
consecutive steps of it, and its reward is their sum, as in the paper's Table II/III. Trials run side by side in
one batched world, which changes nothing about each trial's numbers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from arenas import ArenaSpec, EPuckVectorEnv
from lifelong.agents.networks import NumpyForward, copy_into, from_architecture, sample_actions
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
    env = EPuckVectorEnv(trials, arena, reward_fn=reward_fn)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    forward = None
    if policy.actor is not None:
        net = from_architecture(policy.architecture)
        copy_into(net, policy.actor)
        forward, columns = NumpyForward(net), feature_indices(policy.features)
    per_trial = np.zeros((trials, episodes))
    for e in range(episodes):
        for _ in range(steps):
            if forward is None:
                actions = rng.integers(0, 3, trials)
            else:
                actions = sample_actions(forward(obs[:, columns].astype(np.float32)), rng)
            obs, rewards, *_ = env.step(actions)
            per_trial[:, e] += rewards
    return EvalResult(per_trial.tolist(), [seed + i for i in range(trials)])
