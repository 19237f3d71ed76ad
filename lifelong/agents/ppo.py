"""Proximal policy optimization beside A2C, on the same batched world, networks and hand-written update.

The loop is the on-policy base's (``learn`` -> ``collect_rollouts`` -> ``train``, checkpoints, logs), A2C's
too: PPO changes what a rollout keeps (the critic's values and the actions' log-probabilities when they were
drawn), how advantages are estimated (GAE), and the update (clipped surrogate, minibatch epochs).
Stable-Baselines3's PPO is the reference; where our defaults differ, the field says so.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lifelong.agents import ppo_epoch
from lifelong.agents.config import PPOConfig
from lifelong.agents.networks import sample_actions
from lifelong.agents.on_policy import OnPolicy
from lifelong.agents.update import Losses, categorical_log_prob, gaussian_log_prob, ppo_gradients
from lifelong.errors import TrainingFailed
from lifelong.numerics import linalg


class PPO(OnPolicy):
    """PPO learner for one task in one arena (the arguments are :class:`~lifelong.agents.on_policy.OnPolicy`'s): A2C's
    sibling on :class:`~lifelong.agents.on_policy.OnPolicy`."""

    Config = PPOConfig
    config: PPOConfig

    class Rollout(NamedTuple):
        obs: np.ndarray
        actions: np.ndarray
        rewards: np.ndarray
        returns: np.ndarray
        """(n_steps, robots): GAE advantages plus the values they were estimated from."""
        values: np.ndarray
        log_probs: np.ndarray
        advantages: np.ndarray

    def _rollout_buffers(self, n: int) -> dict[str, np.ndarray]:
        robots = self.config.robots
        return {"values": np.empty((n, robots)), "log_probs": np.empty((n, robots))}

    def _act(self, t: int, x: np.ndarray, extra: dict[str, np.ndarray]) -> np.ndarray:
        """Step ``t``'s actions, keeping each state's value and each action's log-probability as drawn."""
        extra["values"][t] = self._critic_np(x)[:, 0]
        if self.continuous:
            actions, mean = self._draw(x)
            extra["log_probs"][t] = gaussian_log_prob(mean.astype(np.float64),
                                                      self.params.actor.log_std.astype(np.float64),
                                                      actions.astype(np.float64))
            return actions
        logits = self._actor_np(x).astype(np.float64)
        actions = sample_actions(logits, self.rng)
        extra["log_probs"][t] = categorical_log_prob(logits, actions)
        return actions

    def _finish_rollout(self, obs, actions, rewards, ended, stops, extra) -> PPO.Rollout:
        """GAE(lambda) advantages; a maintenance task never ends, an env's episodes may."""
        c, values = self.config, extra["values"]
        advantages = np.empty_like(rewards)
        following, running = self._critic_np(self._x)[:, 0].astype(np.float64), np.zeros(c.robots)
        for t in reversed(range(len(rewards))):
            if stops is not None and stops[t]:  # the episode ended at t: nothing after it counts
                following, running = np.where(ended[t], 0.0, following), np.where(ended[t], 0.0, running)
            delta = rewards[t] + c.gamma * following - values[t]
            running = delta + c.gamma * c.gae_lambda * running
            advantages[t], following = running, values[t]
        return PPO.Rollout(obs, actions, rewards, advantages + values, values, extra["log_probs"], advantages)

    def train(self, rollout: PPO.Rollout) -> Losses:
        """``n_epochs`` passes over the rollout in shuffled minibatches, one clipped-surrogate step each; returns
        the last minibatch's losses."""
        c = self.config
        x = rollout.obs.reshape(-1, rollout.obs.shape[-1])
        actions, old = self._flat_actions(rollout.actions), rollout.log_probs.reshape(-1)
        advantages, returns = rollout.advantages.reshape(-1), rollout.returns.reshape(-1).astype(np.float32)
        losses = Losses(math.nan, math.nan, math.nan)
        whole_epochs = ppo_epoch.fits(self.params, self.optimizer)  # a Gaussian actor and Adam: one call an epoch
        for _ in range(c.n_epochs):
            order = self.rng.permutation(len(x))  # each array shuffled once an epoch, its minibatches slices
            shuffled = [a[order] for a in (x, actions, old, advantages, returns)]
            if whole_epochs:
                losses = ppo_epoch.epoch(self.params, self.optimizer, *shuffled, c.batch_size,
                                         c.normalize_advantage, c.clip_range, c.entropy_coef, c.value_coef)
            else:
                losses = self._epoch(*shuffled)
            if not losses.finite():
                raise TrainingFailed("a loss became NaN or inf; no weights were kept")
        return losses

    def _epoch(self, x: np.ndarray, actions: np.ndarray, old: np.ndarray, advantages: np.ndarray,
               returns: np.ndarray) -> Losses:
        """One epoch over shuffled arrays, a minibatch at a time; returns the last minibatch's losses, or the
        first non-finite ones (before their step)."""
        c = self.config
        losses = Losses(math.nan, math.nan, math.nan)
        for start in range(0, len(x), c.batch_size):
            x_b, actions_b, old_b, adv, returns_b = (a[start:start + c.batch_size] for a in
                                                     (x, actions, old, advantages, returns))
            if c.normalize_advantage and len(adv) > 1:
                adv = linalg.standardized(adv)  # (adv - mean) / (std + 1e-8), numpy's bits
            losses = ppo_gradients(self.params, x_b, actions_b, old_b, adv, returns_b,
                                   c.clip_range, c.entropy_coef, c.value_coef)
            if not losses.finite():
                return losses
            self.optimizer.step()
        return losses

