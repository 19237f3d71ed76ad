"""One PPO epoch for a Gaussian actor and Adam in one numba call: every minibatch's standardized advantages,
critic and actor passes, clipping and Adam step.

Why: after the passes were fused, a Burger minibatch still spent about a third of its time in Python between
the calls (allocating workspaces, the losses, the optimizer's views), 640 times a rollout. This runs the
loop of :meth:`lifelong.agents.ppo.PPO.train` over one shuffled epoch with the same kernels in the same
order, so the same bits (the golden b1 run; ``tests/lifelong/test_update.py`` against the minibatch loop).
Other heads and optimizers take that loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from lifelong.agents import passes
from lifelong.agents.update import (
    ADAM_BETAS,
    ADAM_EPS,
    FlatParameters,
    Losses,
    Optimizer,
    _adam,
    _clip_pair,
    _losses,
    _ppo_gaussian_actor,
    gaussian_entropy,
)
from lifelong.numerics import linalg


@njit(cache=True, error_model="numpy")
def _hidden_units(weights):
    total = 0
    for i in range(len(weights) - 1):
        total += weights[i].shape[0]
    return total


@njit(cache=True, error_model="numpy")
def _epoch(actor_w, actor_b, actor_gw, actor_gb, actor_tanh, log_std, grad_log_std,
           critic_w, critic_b, critic_gw, critic_gb, critic_tanh,
           data, grad, m, v, split, step, lr, max_grad_norm, joint_clip, beta1, beta2, eps,
           x, actions, old_log_prob, advantages, returns, batch_size, normalize, clip_range, entropy_coef,
           value_coef, last_error, last_log_std):
    """Returns (the last minibatch's mean surrogate, its size, the optimizer's step count after the epoch, the
    start of the first minibatch whose losses were not finite, or -1). A minibatch with non-finite losses takes
    no optimizer step, and the epoch stops there, as the Python loop raises there."""
    total = x.shape[0]
    actor_units, critic_units = _hidden_units(actor_w), _hidden_units(critic_w)
    surrogate, size = np.nan, 0
    for start in range(0, total, batch_size):
        stop = min(start + batch_size, total)
        n = stop - start
        adv = advantages[start:stop]
        if normalize and n > 1:
            adv = linalg.standardized(adv)
        x_b = x[start:stop]
        work = n * critic_units
        # numpy rounds the Python float to float32 before it multiplies a float32 array (NEP 50)
        error = passes.value_gradients_kernel(critic_w, critic_b, critic_gw, critic_gb, critic_tanh, x_b,
                                              returns[start:stop], np.float32(2.0 * value_coef / n),
                                              np.empty(work, np.float32), np.empty(work, np.float32),
                                              np.empty(work, np.float32))
        work = n * actor_units
        surrogate = _ppo_gaussian_actor(actor_w, actor_b, actor_gw, actor_gb, actor_tanh, log_std, grad_log_std,
                                        actions[start:stop], old_log_prob[start:stop], adv, clip_range,
                                        entropy_coef, x_b, np.empty(work, np.float32), np.empty(work, np.float32),
                                        np.empty(work, np.float32))
        entropy = 0.0
        for j in range(log_std.shape[0]):
            entropy += log_std[j]
        if not (np.isfinite(surrogate) and np.isfinite(entropy)
                and np.isfinite(value_coef * (linalg.dot(error, error) / n))):
            return surrogate, n, step, start
        if stop == total:  # what the last minibatch's losses are computed from, as they were before its step
            last_error[:n] = error
            last_log_std[:] = log_std
        size = n
        _clip_pair(grad, split, max_grad_norm, joint_clip)
        step += 1
        _adam(data, grad, m, v, step, lr, beta1, beta2, eps)
    return surrogate, size, step, -1


def fits(params: FlatParameters, optimizer: Optimizer) -> bool:
    """Whether :func:`epoch` runs this learner: a Gaussian actor of fewer than 8 actions (the fused head's
    case) and Adam."""
    log_std = params.actor.log_std
    return log_std is not None and len(log_std) < 8 and optimizer.kind == "adam"


def epoch(params: FlatParameters, optimizer: Optimizer, x: np.ndarray, actions: np.ndarray,
          old_log_prob: np.ndarray, advantages: np.ndarray, returns: np.ndarray, batch_size: int,
          normalize: bool, clip_range: float, entropy_coef: float, value_coef: float) -> Losses:
    """One epoch over already shuffled arrays, minibatches of ``batch_size`` in order; returns the last
    minibatch's losses (non-finite ones, where a minibatch's were: the caller stops)."""
    actor, critic = params.actor, params.critic
    last_error = np.empty(min(batch_size, len(x)), np.float32)
    last_log_std = np.empty_like(actor.log_std)
    surrogate, size, optimizer.steps, failed = _epoch(
        actor.weights, actor.biases, params.actor_grad.weights, params.actor_grad.biases,
        params.actor_spec.activation == "tanh", actor.log_std, params.actor_grad.log_std,
        critic.weights, critic.biases, params.critic_grad.weights, params.critic_grad.biases,
        params.critic_spec.activation == "tanh",
        params.data, params.grad, optimizer.m, optimizer.v, params.split, optimizer.steps, optimizer.lr,
        optimizer.max_grad_norm, optimizer.joint_clip, *ADAM_BETAS, ADAM_EPS,
        np.ascontiguousarray(x, np.float32), np.ascontiguousarray(actions, np.float32),
        np.ascontiguousarray(old_log_prob, np.float64), np.ascontiguousarray(advantages, np.float64),
        np.ascontiguousarray(returns, np.float32), batch_size, normalize, clip_range, entropy_coef, value_coef,
        last_error, last_log_std)
    if failed >= 0:
        return Losses(float(-surrogate), float("nan"), float("nan"))
    return _losses(-surrogate, gaussian_entropy(last_log_std), last_error[:size],
                   returns[len(x) - size:], value_coef)
