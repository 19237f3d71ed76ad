"""The A2C gradient step written out by hand: losses, backpropagation, gradient clipping and the optimizer.

Why not autograd: for two 12-32-3 networks and a 512-sample batch, torch spends almost all of a step in
per-operation overhead (about 2 ms, more than collecting the batch). The same step in a few numpy matrix
products and small numba loops takes an eighth of that. ``tests/lifelong/test_update.py`` holds
it equal to torch's autograd, ``clip_grad_norm_`` and ``Adam`` / ``RMSprop`` on the same batch.

The kernels use numba's numpy error model: its default checks every division for a zero divisor (to raise
ZeroDivisionError), and that branch keeps a loop from vectorizing (Adam's step took 3.5x as long); none of them
divides by zero, and the results are the same bits.

The parameters of both networks live in one float32 buffer; the torch modules' parameters are rebound to
views of it, so ``state_dict()``, :class:`NumpyForward` and ``copy_into`` see every update without copies.
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numpy as np
import torch
from numba import njit

from lifelong.agents import passes
from lifelong.agents import spec as network_spec
from lifelong.agents.config import GRAD_CLIPS, OPTIMIZERS
from lifelong.agents.passes import Activations
from lifelong.agents.spec import Network, NetworkSpec
from lifelong.errors import InputError
from lifelong.numerics import linalg
from lifelong.numerics import portable_math as pm
from lifelong.numerics.kernel_cache import forget_if_changed

ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8
RMSPROP_ALPHA = 0.99
RMSPROP_EPS = 1e-8
"""torch's defaults, so that a stored hyperparameter set means the same as with torch's optimizers."""


class Layers(NamedTuple):
    """Views of one network's parameters (or their gradients) in the flat buffer, in the spec's order."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    log_std: np.ndarray | None = None
    """A Gaussian head's state-independent log-std."""


def _parameters(net: Network) -> list[torch.Tensor]:
    named = dict(net.named_parameters())
    return [named[k] for k in net.spec.keys()]


def _views(buffer: np.ndarray, net: Network, offset: int) -> tuple[Layers, int]:
    views = []
    for p in _parameters(net):
        views.append(buffer[offset:offset + p.numel()].reshape(p.shape))
        offset += p.numel()
    depth = net.spec.depth
    log_std = views[2 * depth] if net.spec.head.kind == "gaussian" else None
    return Layers(tuple(views[0:2 * depth:2]), tuple(views[1:2 * depth:2]), log_std), offset


class FlatParameters:
    """Actor and critic parameters in one buffer, with gradient and optimizer-state buffers of the same layout."""

    def __init__(self, actor: Network, critic: Network) -> None:
        size = sum(p.numel() for p in (*actor.parameters(), *critic.parameters()))
        self.data = np.empty(size, np.float32)
        self.grad = np.zeros(size, np.float32)
        self.actor, split = _views(self.data, actor, 0)
        self.critic, _ = _views(self.data, critic, split)
        self.actor_grad, _ = _views(self.grad, actor, 0)
        self.critic_grad, _ = _views(self.grad, critic, split)
        self.actor_spec, self.critic_spec = actor.spec, critic.spec
        self.split = split
        with torch.no_grad():
            for net, views in ((actor, self.actor), (critic, self.critic)):
                flat = [v for pair in zip(views.weights, views.biases) for v in pair]
                flat += [views.log_std] if views.log_std is not None else []
                for p, view in zip(_parameters(net), flat):
                    view[...] = p.detach().numpy()
                    p.data = torch.from_numpy(view)


class Losses(NamedTuple):
    policy: float
    entropy: float
    """Mean entropy of the policy (nats). The loss *subtracts* ``entropy_coef`` times it: a bonus for keeping
    the policy uncertain."""
    value: float
    """Critic loss, value_coef x mean squared error."""
    explained_variance: float = math.nan
    """1 - Var(R - V) / Var(R) over the batch: 1 is a perfect critic, 0 no better than a constant; NaN when
    the returns do not vary. Not a loss: it never stops training."""

    def finite(self) -> bool:
        """Whether the losses (not the explained variance) are finite."""
        return math.isfinite(self.policy) and math.isfinite(self.entropy) and math.isfinite(self.value)


@njit(cache=True, error_model="numpy")
def _categorical_head(logits, actions, advantages, entropy_coef, d_logits):
    """Softmax policy loss and entropy bonus: writes d loss / d logits, returns (policy loss, entropy).

    The loss is ``-mean(log pi(a) A) - entropy_coef mean(H)``. d/dz of -log pi(a) A is (pi - onehot(a)) A;
    d/dz_j of -H = sum_k pi_k log pi_k is pi_j (log pi_j - that sum).
    """
    n, k = logits.shape
    probs = np.empty(k)
    log_probs = np.empty(k)
    policy, neg_entropy = 0.0, 0.0
    for i in range(n):
        top = logits[i, 0]
        for a in range(1, k):
            top = max(top, logits[i, a])
        total = 0.0
        for a in range(k):
            probs[a] = pm.exp(logits[i, a] - top)
            total += probs[a]
        log_total = pm.log(total)
        row = 0.0
        for a in range(k):
            probs[a] /= total
            log_probs[a] = logits[i, a] - top - log_total
            row += probs[a] * log_probs[a]
        adv = advantages[i]
        for a in range(k):
            d_logits[i, a] = probs[a] * (adv + entropy_coef * (log_probs[a] - row)) / n
        d_logits[i, actions[i]] -= adv / n
        policy -= log_probs[actions[i]] * adv
        neg_entropy += row
    return policy / n, -neg_entropy / n


HALF_LOG_2PI = 0.9189385332046727
"""log(2 pi) / 2, written out: the C library's log may round it otherwise on another CPU."""


def gaussian_log_prob(mean: np.ndarray, log_std: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """log N(a; mean, exp(log_std)^2), summed over the action's dimensions, one per row."""
    z = (actions - mean) * pm.exp_array(-np.asarray(log_std, np.float64))
    return (-0.5 * z * z - log_std - HALF_LOG_2PI).sum(axis=1)


def categorical_log_prob(logits: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """log softmax(logits)[a], one per row."""
    z = logits - logits.max(axis=1, keepdims=True)
    z = np.asarray(z, np.float64)
    return (z - pm.log_array(pm.exp_array(z).sum(axis=1, keepdims=True)))[np.arange(len(actions)), actions]


def gaussian_entropy(log_std: np.ndarray) -> float:
    """A diagonal Gaussian's entropy: the same in every state, since its log-std is state-independent."""
    return float((log_std + 0.5 + HALF_LOG_2PI).sum())


def _gaussian_head(mean: np.ndarray, log_std: np.ndarray, actions: np.ndarray, advantages: np.ndarray,
                   entropy_coef: float, d_mean: np.ndarray, d_log_std: np.ndarray) -> tuple[float, float]:
    """Gaussian policy loss and entropy bonus: writes d loss / d mean and d loss / d log-std, returns
    (policy loss, entropy).

    With z = (a - mean) / std, log pi = -z^2 / 2 - log std - log(2 pi) / 2: d(-log pi A)/d mean = -A z / std and
    d(-log pi A)/d log std = -A (z^2 - 1); the entropy, sum(log std) + const, adds -entropy_coef to the second.
    """
    n = len(mean)
    inverse_std = pm.exp_array(-np.asarray(log_std, np.float64))
    z = (actions - mean) * inverse_std
    log_prob = (-0.5 * z * z - log_std - HALF_LOG_2PI).sum(axis=1)
    d_mean[...] = (-advantages[:, None] * z * inverse_std / n).astype(d_mean.dtype)
    d_log_std[...] = (-(advantages[:, None] * (z * z - 1.0)).sum(axis=0) / n - entropy_coef).astype(d_log_std.dtype)
    return float(-(log_prob * advantages).mean()), gaussian_entropy(log_std)


@njit(cache=True, error_model="numpy")
def _ppo_gaussian_head(mean, log_std, actions, old_log_prob, advantages, clip_range, entropy_coef, d_mean,
                       d_log_std, surrogate):
    """PPO's clipped surrogate through a Gaussian head in one pass: writes d loss / d mean, d loss / d log-std
    and each sample's surrogate. The same operations in the same order and types as the numpy path
    (:func:`gaussian_log_prob`, the ratio and clip of :func:`ppo_gradients`, :func:`_gaussian_head`), so the
    same bits, without its thirty small array operations a minibatch (a fifth of a Burger update)."""
    n, k = mean.shape
    inverse_std = np.empty(k)
    sums = np.zeros(k)
    for j in range(k):
        inverse_std[j] = pm.exp(-np.float64(log_std[j]))
    z = np.empty(k)
    for i in range(n):
        log_prob = 0.0  # numpy's sums start from +0 and add in order (a row of fewer than 8, a column of any)
        for j in range(k):
            z[j] = np.float64(actions[i, j] - mean[i, j]) * inverse_std[j]
            log_prob += -0.5 * z[j] * z[j] - np.float64(log_std[j]) - HALF_LOG_2PI
        ratio = pm.exp(log_prob - np.float64(old_log_prob[i]))
        clipped = min(max(ratio, 1.0 - clip_range), 1.0 + clip_range)
        advantage = np.float64(advantages[i])
        unclipped, bounded = ratio * advantage, clipped * advantage
        surrogate[i] = min(unclipped, bounded)
        weight = unclipped if unclipped <= bounded else 0.0
        for j in range(k):
            d_mean[i, j] = -weight * z[j] * inverse_std[j] / n
            sums[j] += weight * (z[j] * z[j] - 1.0)
    for j in range(k):
        d_log_std[j] = -sums[j] / n - entropy_coef


@njit(cache=True, error_model="numpy")
def _ppo_gaussian_actor(weights, biases, grad_weights, grad_biases, tanh, log_std, grad_log_std, actions,
                        old_log_prob, advantages, clip_range, entropy_coef, x, pre, hidden, inputs):
    """The actor's forward pass, :func:`_ppo_gaussian_head` and the backward pass in one call; returns the mean
    surrogate (numpy's ``mean``, the same bits)."""
    n = x.shape[0]
    mean = np.empty((n, weights[-1].shape[0]), np.float32)
    passes.forward_kernel(weights, biases, tanh, x, pre, hidden, inputs, mean)
    d_mean = np.empty_like(mean)
    surrogate = np.empty(n)
    _ppo_gaussian_head(mean, log_std, actions, old_log_prob, advantages, clip_range, entropy_coef, d_mean,
                       grad_log_std, surrogate)
    passes.backward_kernel(weights, grad_weights, grad_biases, tanh, x, pre, hidden, inputs, d_mean)
    return linalg.pairwise_sum(surrogate, 0, n) / n


def forward(spec: NetworkSpec, layers: Layers, x: np.ndarray) -> tuple[Activations, np.ndarray]:
    """The network's output for batch ``x``, (batch, outputs), and what :func:`backward` needs."""
    return passes.forward(layers.weights, layers.biases, spec.activation == "tanh", x)


def backward(spec: NetworkSpec, layers: Layers, grads: Layers, cache: Activations, d_out: np.ndarray) -> None:
    """Write d loss / d parameters into ``grads`` given d loss / d output, (batch, outputs), at any depth."""
    passes.backward(layers.weights, grads.weights, grads.biases, spec.activation == "tanh", cache, d_out)


def a2c_gradients(params: FlatParameters, x: np.ndarray, actions: np.ndarray, returns: np.ndarray,
                  entropy_coef: float, value_coef: float) -> Losses:
    """Gradients of the A2C losses into ``params.grad``; returns the losses.

    Actor: ``-mean(log pi(a|s) A) - entropy_coef mean(H(pi(.|s)))`` with ``A = R - V(s)`` held constant;
    critic: ``value_coef mean((R - V(s))^2)``. :func:`reference_a2c_loss` is the same in torch.
    """
    error = _critic_gradients(params, x, returns, value_coef)
    cache, out = forward(params.actor_spec, params.actor, x)
    policy, entropy = _actor_gradients(params, cache, out, actions, -error, entropy_coef)
    return _losses(policy, entropy, error, returns, value_coef)


def _critic_gradients(params: FlatParameters, x: np.ndarray, returns: np.ndarray, value_coef: float) -> np.ndarray:
    """The critic's loss, ``value_coef mean((R - V(s))^2)``, into its gradient; returns V(s) - R."""
    critic, grads = params.critic, params.critic_grad
    return passes.value_gradients(critic.weights, critic.biases, grads.weights, grads.biases,
                                  params.critic_spec.activation == "tanh", x, returns, value_coef)


def _actor_gradients(params: FlatParameters, cache: Activations, out: np.ndarray, actions: np.ndarray,
                     weights: np.ndarray, entropy_coef: float) -> tuple[float, float]:
    """``-mean(log pi(a|s) w) - entropy_coef mean(H)`` (w held constant) into the actor's gradient, through
    its head; returns (that policy loss, the entropy)."""
    d_out = np.empty_like(out)
    if params.actor_spec.head.kind == "gaussian":
        policy, entropy = _gaussian_head(out, params.actor.log_std, actions, weights, entropy_coef, d_out,
                                         params.actor_grad.log_std)
    else:
        policy, entropy = _categorical_head(out, actions, weights, entropy_coef, d_out)
    backward(params.actor_spec, params.actor, params.actor_grad, cache, d_out)
    return policy, entropy


def _losses(policy: float, entropy: float, error: np.ndarray, returns: np.ndarray, value_coef: float) -> Losses:
    squared_error = linalg.dot(error, error) / len(error)
    return Losses(policy, entropy, value_coef * squared_error, _explained_variance(returns, error, squared_error))


def ppo_gradients(params: FlatParameters, x: np.ndarray, actions: np.ndarray, old_log_prob: np.ndarray,
                  advantages: np.ndarray, returns: np.ndarray, clip_range: float, entropy_coef: float,
                  value_coef: float, fused: bool = True) -> Losses:
    """Gradients of PPO's losses on one minibatch into ``params.grad``; returns the losses.

    Actor: ``-mean(min(r A, clip(r, 1 - eps, 1 + eps) A)) - entropy_coef mean(H)`` with ``r = pi(a|s) /
    pi_old(a|s)``; critic: ``value_coef mean((R - V(s))^2)`` (Stable-Baselines3's defaults: no value clipping).
    Where the unclipped term is the smaller (or they tie), d/d log pi of ``-r A`` is ``-r A``; where the clipped
    one is, r lies outside the clip range and the gradient is 0. So the step is A2C's with each sample's weight
    ``r A`` or 0, which the heads' kernels take as their advantages. :func:`reference_ppo_loss` is the same in
    torch. A Gaussian head of fewer than 8 actions takes the surrogate in one numba pass with the same bits as
    the numpy operations it replaces (``fused=False`` runs those: the reference its test compares with)."""
    error = _critic_gradients(params, x, returns, value_coef)
    actor, grads = params.actor, params.actor_grad
    if fused and params.actor_spec.head.kind == "gaussian" and len(actor.log_std) < 8:  # numpy sums 8+ pairwise
        surrogate = _ppo_gaussian_actor(actor.weights, actor.biases, grads.weights, grads.biases,
                                        params.actor_spec.activation == "tanh", actor.log_std, grads.log_std,
                                        actions, old_log_prob, advantages, clip_range, entropy_coef,
                                        *passes.workspace(actor.weights, x))
        return _losses(-surrogate, gaussian_entropy(actor.log_std), error, returns, value_coef)
    cache, out = forward(params.actor_spec, params.actor, x)
    if params.actor_spec.head.kind == "gaussian":
        log_prob = gaussian_log_prob(out, params.actor.log_std, actions)
    else:
        log_prob = categorical_log_prob(out, actions)
    ratio = pm.exp_array(np.asarray(log_prob - old_log_prob, np.float64))
    clipped = np.clip(ratio, 1.0 - clip_range, 1.0 + clip_range)
    surrogate = np.minimum(ratio * advantages, clipped * advantages)
    weights = np.where(ratio * advantages <= clipped * advantages, ratio * advantages, 0.0)
    _, entropy = _actor_gradients(params, cache, out, actions, weights, entropy_coef)
    return _losses(float(-surrogate.mean()), entropy, error, returns, value_coef)


def reference_a2c_loss(actor: Network, critic: Network, x: torch.Tensor, actions: torch.Tensor,
                       returns: torch.Tensor, entropy_coef: float, value_coef: float) -> tuple[torch.Tensor, Losses]:
    """The A2C loss in torch autograd: the executable specification :func:`a2c_gradients` is tested against.

    Returns the total loss to differentiate and its parts."""
    values = critic(x).squeeze(1)
    value_loss = value_coef * (returns - values).pow(2).mean()
    advantages = returns - values.detach()
    out = actor(x)
    if actor.spec.head.kind == "gaussian":
        dist = torch.distributions.Normal(out, actor.log_std.exp())
        log_prob = dist.log_prob(actions).sum(dim=1)
        entropy = dist.entropy().sum(dim=1).mean()
    else:
        log_probs = torch.log_softmax(out, dim=1)
        log_prob = log_probs.gather(1, actions[:, None]).squeeze(1)
        entropy = -(log_probs.exp() * log_probs).sum(dim=1).mean()
    policy_loss = -(log_prob * advantages).mean()
    total = policy_loss - entropy_coef * entropy + value_loss
    return total, Losses(policy_loss.item(), entropy.item(), value_loss.item())


def _explained_variance(returns: np.ndarray, error: np.ndarray, squared_error: float) -> float:
    """1 - Var(R - V) / Var(R), from sums the update computes anyway (a few microseconds a batch)."""
    n = len(returns)
    mean_returns = float(returns.sum()) / n
    var_returns = linalg.dot(returns, returns) / n - mean_returns * mean_returns
    if var_returns <= 0:
        return math.nan
    mean_error = float(error.sum()) / n
    return 1.0 - (squared_error - mean_error * mean_error) / var_returns


@njit(cache=True, error_model="numpy")
def _clip_pair(grad, split, max_norm, joint):
    """torch's ``clip_grad_norm_`` on ``grad[:split]`` and on ``grad[split:]`` (actor and critic): each scaled
    so its 2-norm is at most ``max_norm``; or, ``joint``, both by one factor, so that their norm together is
    (Stable-Baselines3's, whose optimizer holds both networks). Each norm is a sequential sum; the two chains of
    additions run interleaved, so the loop waits on neither (twice as fast as one after the other, the same
    bits)."""
    first, second = grad[:split], grad[split:]
    common = min(first.shape[0], second.shape[0])
    total_first, total_second = 0.0, 0.0
    for i in range(common):
        total_first += first[i] * first[i]
        total_second += second[i] * second[i]
    for i in range(common, first.shape[0]):
        total_first += first[i] * first[i]
    for i in range(common, second.shape[0]):
        total_second += second[i] * second[i]
    if joint:
        total_first = total_second = total_first + total_second
    for part, total in ((first, total_first), (second, total_second)):
        coef = max_norm / (math.sqrt(total) + 1e-6)
        if coef < 1.0:
            for i in range(part.shape[0]):
                part[i] *= coef


@njit(cache=True, error_model="numpy")
def _adam(data, grad, m, v, step, lr, beta1, beta2, eps):
    step_size = lr / (1.0 - pm.power(beta1, step))
    correction2 = math.sqrt(1.0 - pm.power(beta2, step))
    for i in range(data.shape[0]):
        g = grad[i]
        m[i] += (1.0 - beta1) * (g - m[i])
        v[i] = beta2 * v[i] + (1.0 - beta2) * g * g
        data[i] -= step_size * m[i] / (math.sqrt(v[i]) / correction2 + eps)


@njit(cache=True, error_model="numpy")
def _rmsprop(data, grad, v, lr, alpha, eps):
    for i in range(data.shape[0]):
        g = grad[i]
        v[i] = alpha * v[i] + (1.0 - alpha) * g * g
        data[i] -= lr * g / (math.sqrt(v[i]) + eps)


def adam_step(data: np.ndarray, grad: np.ndarray, m: np.ndarray, v: np.ndarray, step: int, lr: float) -> None:
    """One step of torch's Adam (its default betas and eps) on flat float32 ``data`` in place, with its moments
    ``m`` and ``v``; ``step`` counts from 1. torch's own Adam takes its square root from MKL's vector library,
    whose bits differ between CPUs (docs/reproducibility.md); this one does not."""
    _adam(data, grad, m, v, step, lr, *ADAM_BETAS, ADAM_EPS)


class Optimizer:
    """Adam or RMSprop over a :class:`FlatParameters` buffer, clipping each network's gradient first (or both
    together, ``clip="joint"``).

    Its state (moments and step count) is plain arrays, which checkpoints store so a resumed run continues
    exactly where it stopped.
    """

    KINDS = OPTIMIZERS
    CLIPS = GRAD_CLIPS

    def __init__(self, kind: str, params: FlatParameters, lr: float, max_grad_norm: float,
                 clip: str = "per-network") -> None:
        if kind not in self.KINDS:
            raise InputError(f"optimizer must be one of {', '.join(self.KINDS)}, got {kind!r}")
        if clip not in self.CLIPS:
            raise InputError(f"grad_clip must be one of {', '.join(self.CLIPS)}, got {clip!r}")
        self.kind, self.params, self.lr, self.max_grad_norm = kind, params, lr, max_grad_norm
        self.joint_clip = clip == "joint"
        self.m = np.zeros_like(params.data)
        self.v = np.zeros_like(params.data)
        self.steps = 0

    def step(self) -> None:
        p = self.params
        _clip_pair(p.grad, p.split, self.max_grad_norm, self.joint_clip)
        self.steps += 1
        if self.kind == "adam":
            _adam(p.data, p.grad, self.m, self.v, self.steps, self.lr, *ADAM_BETAS, ADAM_EPS)
        else:
            _rmsprop(p.data, p.grad, self.v, self.lr, RMSPROP_ALPHA, RMSPROP_EPS)




def reference_ppo_loss(actor: Network, critic: Network, x: torch.Tensor, actions: torch.Tensor,
                       old_log_prob: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor,
                       clip_range: float, entropy_coef: float, value_coef: float) -> tuple[torch.Tensor, Losses]:
    """PPO's loss in torch autograd (Stable-Baselines3's ``PPO.train`` without value clipping): what
    :func:`ppo_gradients` is tested against."""
    values = critic(x).squeeze(1)
    value_loss = value_coef * (returns - values).pow(2).mean()
    out = actor(x)
    if actor.spec.head.kind == "gaussian":
        dist = torch.distributions.Normal(out, actor.log_std.exp())
        log_prob, entropy = dist.log_prob(actions).sum(dim=1), dist.entropy().sum(dim=1).mean()
    else:
        log_probs = torch.log_softmax(out, dim=1)
        log_prob = log_probs.gather(1, actions[:, None]).squeeze(1)
        entropy = -(log_probs.exp() * log_probs).sum(dim=1).mean()
    ratio = torch.exp(log_prob - old_log_prob)
    policy_loss = -torch.min(ratio * advantages, torch.clamp(ratio, 1 - clip_range, 1 + clip_range) * advantages).mean()
    total = policy_loss - entropy_coef * entropy + value_loss
    return total, Losses(policy_loss.item(), entropy.item(), value_loss.item())


forget_if_changed(sys.modules[__name__], network_spec, pm)  # kernels compile NEGATIVE_SLOPE and pm in
