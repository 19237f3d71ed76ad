"""Advantage actor-critic (the paper's learner) on :class:`~lifelong.agents.on_policy.OnPolicy`: n-step
returns bootstrapped from the critic, and one gradient step for the actor and one for the critic a rollout."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lifelong.agents.config import A2CConfig, Budget, ProgressCallback, TrainResult  # noqa: F401  (as before)
from lifelong.agents.on_policy import OnPolicy, Progress  # noqa: F401  (Progress: lifelong.agents.a2c's, as before)
from lifelong.agents.update import Losses, a2c_gradients
from lifelong.errors import TrainingFailed


class A2C(OnPolicy):
    """A2C learner for one task in one arena (the arguments are :class:`~lifelong.agents.on_policy.OnPolicy`'s)."""

    Config = A2CConfig
    config: A2CConfig

    class Rollout(NamedTuple):
        obs: np.ndarray
        """(n_steps, robots, features) float32."""
        actions: np.ndarray
        rewards: np.ndarray
        """(n_steps, robots)."""
        returns: np.ndarray
        """(n_steps, robots) n-step discounted returns bootstrapped from the critic."""

    def _finish_rollout(self, obs, actions, rewards, ended, stops, extra) -> A2C.Rollout:
        returns = np.empty_like(rewards)
        running = self._critic_np(self._x)[:, 0].astype(np.float64)
        for t in reversed(range(len(rewards))):
            if stops is not None and stops[t]:  # an episode ended at t: its return stops there
                running = np.where(ended[t], 0.0, running)
            running = rewards[t] + self.config.gamma * running
            returns[t] = running
        return A2C.Rollout(obs, actions, rewards, returns)

    def train(self, rollout: A2C.Rollout) -> Losses:
        """One gradient step for the actor and one for the critic (critic: regress V(s) on the n-step return;
        actor: raise the log-probability of actions with positive advantage, keep the entropy up)."""
        c = self.config
        losses = a2c_gradients(self.params, rollout.obs.reshape(-1, rollout.obs.shape[-1]),
                               self._flat_actions(rollout.actions), rollout.returns.reshape(-1).astype(np.float32),
                               c.entropy_coef, c.value_coef)
        if not losses.finite():
            raise TrainingFailed("a loss became NaN or inf; no weights were kept")
        self.optimizer.step()
        return losses
