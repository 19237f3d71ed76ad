"""Actor and critic networks built from their :class:`~lifelong.agents.spec.NetworkSpec`: the paper's is input ->
fully connected -> LeakyReLU -> fully connected (Section IV); any depth and a Gaussian head follow the same
path. Here: the initial networks a seed gives, their stored description, the numpy forward of the rollout and of
evaluation, and the fused numba sampling kernels of the paper's one-hidden-layer categorical actor."""

from __future__ import annotations

import math
import numbers
import sys
import zlib
from collections.abc import Sequence

import numpy as np
import torch
from numba import njit
from torch import nn

from lifelong.agents import passes
from lifelong.agents import spec as spec_module
from lifelong.agents.config import WEIGHT_INITS
from lifelong.agents.spec import LOG_STD, NEGATIVE_SLOPE, Head, Network, NetworkSpec, categorical, gaussian, value
from lifelong.arenas.features import PAPER_FEATURES
from lifelong.numerics import linalg
from lifelong.numerics import portable_math as pm
from lifelong.numerics.kernel_cache import forget_if_changed

HIDDEN_WEIGHT, HIDDEN_BIAS = "0.weight", "0.bias"
"""State-dict keys of the first linear layer, whose columns are the input features (composition widens it)."""
OUTPUT_WEIGHT, OUTPUT_BIAS = "2.weight", "2.bias"
"""The output layer's keys in the paper's one-hidden-layer network (``NetworkSpec.weight(-1)`` in general)."""
PAPER_HEAD = categorical(3)
"""The e-puck's three actions: turn left, forward, turn right."""


def hidden_layers(hidden: int | Sequence[int]) -> tuple[int, ...]:
    """``A2CConfig.hidden`` as layer widths: one number is one hidden layer (the paper's 32)."""
    return (int(hidden),) if isinstance(hidden, numbers.Integral) else tuple(int(h) for h in hidden)


def make_network(inputs: int, hidden: int | Sequence[int], outputs: int) -> Network:
    """An actor with ``outputs`` action logits, or (``outputs`` = 1) a critic; LeakyReLU hidden layers."""
    return NetworkSpec(inputs, hidden_layers(hidden), categorical(outputs) if outputs > 1 else value()).module()


HIDDEN_GAIN, POLICY_GAIN, VALUE_GAIN = math.sqrt(2.0), 0.01, 1.0
"""Stable-Baselines3's gains for an orthogonal initialization: the hidden layers, the actor's output (its first
actions near 0, its first Gaussian means near the middle of the drive's range), the critic's output."""


def initial_networks(features: Sequence[str], hidden: int | Sequence[int], seed: int,
                     head: Head = PAPER_HEAD, activation: str = "leaky_relu",
                     weight_init: str = "torch") -> tuple[Network, Network]:
    """The (actor, critic) a run with ``seed`` starts from.

    Both are cut from one full-state network per seed: a task-specific network keeps the first-layer columns
    of its features. So every skill trained with one seed shares its hidden units' starting point, whatever
    its representation, which is what weight averaging (methods 1 and 2) and task arithmetic rely on. The
    full network reads the paper's 12 features; a feature of another sensor gets a column drawn from the seed
    and its name alone, so it is the same whatever else is registered. ``weight_init="orthogonal"`` then
    redraws every weight as :func:`orthogonalize` says.
    """
    if weight_init not in WEIGHT_INITS:
        raise ValueError(f"weight_init must be one of {', '.join(WEIGHT_INITS)}, got {weight_init!r}")
    layers = hidden_layers(hidden)
    actor_spec = NetworkSpec(len(PAPER_FEATURES), layers, head, activation)
    critic_spec = NetworkSpec(len(PAPER_FEATURES), layers, value(), activation)
    generator_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    full = actor_spec.module(), critic_spec.module()
    torch.random.set_rng_state(generator_state)
    nets = actor_spec.with_inputs(len(features)).module(), critic_spec.with_inputs(len(features)).module()
    with torch.no_grad():
        for role, net, source in zip(("actor", "critic"), nets, full):
            for col, name in enumerate(features):
                net[0].weight[:, col] = (source[0].weight[:, PAPER_FEATURES.index(name)] if name in PAPER_FEATURES
                                         else _extra_column(name, role, layers[0], seed))
            target, origin = net.state_dict(), source.state_dict()
            for key in net.spec.keys():
                if key != HIDDEN_WEIGHT:
                    target[key].copy_(origin[key])
    if weight_init == "orthogonal":
        orthogonalize(nets, features, seed)
    return nets


def orthogonalize(nets: tuple[Network, Network], features: Sequence[str], seed: int) -> None:
    """Stable-Baselines3's initialization, in place: every weight matrix orthogonal (semi-orthogonal when not
    square) times a gain (:data:`HIDDEN_GAIN`, :data:`POLICY_GAIN`, :data:`VALUE_GAIN`), every bias 0.

    The first layer keeps the property representations rely on, that a feature's column depends on the seed
    and its name alone: each column is a normal vector scaled to the gain, the norm an orthogonal matrix's
    column has (random columns of 64 units are nearly orthogonal to one another). The deeper layers are drawn
    from the seed and their place. Drawn with numpy and orthonormalized in a fixed order
    (:func:`lifelong.numerics.linalg.orthonormal_rows`), so a seed gives the same bits on every CPU."""
    for role, net, out_gain in zip(("actor", "critic"), nets, (POLICY_GAIN, VALUE_GAIN)):
        spec, state = net.spec, net.state_dict()
        with torch.no_grad():
            first = state[spec.weight(0)]
            for col, name in enumerate(features):
                column = _normal(f"{seed}/{role}/{name}/orthogonal", (first.shape[0],))
                column *= HIDDEN_GAIN / np.sqrt(linalg.dot(column, column))
                first[:, col] = torch.from_numpy(column.astype(np.float32))
            for layer in range(1, spec.depth):
                weight = state[spec.weight(layer)]
                gain = out_gain if layer == spec.depth - 1 else HIDDEN_GAIN
                weight.copy_(torch.from_numpy(_orthogonal(f"{seed}/{role}/{layer}/orthogonal", weight.shape, gain)))
            for layer in range(spec.depth):
                state[spec.bias(layer)].zero_()


def _normal(key: str, shape: tuple[int, ...]) -> np.ndarray:
    return np.random.default_rng(zlib.crc32(key.encode())).standard_normal(shape)


def _orthogonal(key: str, shape: tuple[int, ...], gain: float) -> np.ndarray:
    """A (rows, cols) float32 matrix with orthonormal rows (or columns, if there are more rows), times ``gain``."""
    rows, cols = shape
    if rows <= cols:
        q = linalg.orthonormal_rows(_normal(key, (rows, cols)))
    else:
        q = linalg.orthonormal_rows(_normal(key, (cols, rows))).T
    return np.ascontiguousarray(q * gain, dtype=np.float32)


def robot_head(robot: str | None) -> Head:
    """The actor head of a skill of ``robot``: the e-puck's three discrete actions, a diagonal Gaussian over
    (v, w) in [-1, 1]^2 for a robot with continuous actions, else a softmax over its robot file's actions."""
    from lifelong.arenas.robot_files import load_robot

    spec = load_robot(robot)
    if spec.continuous:
        return gaussian(2, (-1.0, -1.0), (1.0, 1.0))
    return categorical(len(spec.actions.names))


def _extra_column(name: str, role: str, hidden: int, seed: int) -> torch.Tensor:
    """First-layer column of a feature beyond the paper's: uniform in nn.Linear's bound for the full network's
    fan-in, from a generator seeded by the run's seed and the feature's name."""
    generator = torch.Generator().manual_seed(zlib.crc32(f"{seed}/{role}/{name}".encode()))
    bound = 1.0 / math.sqrt(len(PAPER_FEATURES))
    return (torch.rand(hidden, generator=generator, dtype=torch.float32) * 2.0 - 1.0) * bound


def architecture(net: Network) -> dict:
    """A JSON-ready description that :func:`from_architecture` rebuilds."""
    return net.spec.to_dict()


def from_architecture(arch: dict) -> Network:
    return NetworkSpec.from_dict(arch).module()


def state_architecture(state: dict[str, torch.Tensor], template: dict) -> dict:
    """``template`` (a stored architecture) with the input and hidden widths that ``state`` really has."""
    return NetworkSpec.of_state(state, NetworkSpec.from_dict(template)).to_dict()


class NumpyForward:
    """The same network evaluated in numpy on views of the torch parameters.

    For a batch of 64 twelve-bit states this is several times faster than a torch call, which matters on the
    rollout path; the views share memory with the parameters, so optimizer steps are seen at once. The paper's
    one-hidden-layer network also exposes ``w1, b1, w2, b2`` for the fused sampling kernels.
    """

    def __init__(self, net: Network) -> None:
        self.spec = net.spec
        self.state = {k: v.detach().numpy() for k, v in net.state_dict().items()}
        self.fused = self.spec.depth == 2 and self.spec.activation == "leaky_relu" and \
            self.spec.head.kind != "gaussian"
        if self.fused:
            self.w1, self.b1 = self.state[HIDDEN_WEIGHT], self.state[HIDDEN_BIAS]
            self.w2, self.b2 = self.state[OUTPUT_WEIGHT], self.state[OUTPUT_BIAS]
        weights = tuple(self.state[self.spec.weight(i)] for i in range(self.spec.depth))
        biases = tuple(self.state[self.spec.bias(i)] for i in range(self.spec.depth))
        # one numba call a batch, the same bits as spec.forward, on the views themselves (never copies)
        contiguous = all(a.flags.c_contiguous and a.dtype == np.float32 for a in weights + biases)
        self.leaky_layers = (weights, biases) if contiguous and self.spec.activation == "leaky_relu" else None
        """(weights, biases) where :func:`passes.evaluate_leaky` runs this network (else None):
        :class:`passes.StackedLeaky` stacks such networks."""

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.leaky_layers is not None:
            return passes.evaluate_leaky(*self.leaky_layers, x)
        return self.spec.forward(self.state, x)


def numpy_actor(arch: dict, state: dict[str, torch.Tensor]) -> NumpyForward:
    """A stored actor (its architecture and state dict) as a numpy forward pass."""
    net = from_architecture(arch)
    copy_into(net, state)
    return NumpyForward(net)


@njit(cache=True, inline="always", error_model="numpy")
def _sample_row(x, w1, b1, w2, b2, u, h, logits):
    """Actor forward pass for one state and a categorical draw from its softmax (u uniform in [0, 1))."""
    hidden = w1.shape[0]
    for j in range(hidden):
        acc = b1[j]
        for k in range(x.shape[0]):
            acc += w1[j, k] * x[k]
        h[j] = acc if acc > 0 else NEGATIVE_SLOPE * acc
    return _draw(h, w2, b2, u, logits, hidden)


@njit(cache=True, inline="always", error_model="numpy")
def _draw(h, w2, b2, u, logits, hidden):
    """The output layer over the first ``hidden`` units of ``h`` and a categorical draw from its softmax."""
    outputs = w2.shape[0]
    top = -np.inf
    for a in range(outputs):
        acc = b2[a]
        for j in range(hidden):
            acc += w2[a, j] * h[j]
        logits[a] = acc
        top = max(top, acc)
    total = 0.0
    for a in range(outputs):
        logits[a] = pm.exp(logits[a] - top)
        total += logits[a]
    threshold, cumulative = u * total, 0.0
    for a in range(outputs):
        cumulative += logits[a]
        if threshold < cumulative:
            return a
    return outputs - 1


@njit(cache=True, error_model="numpy")
def _policy_sample(x, w1, b1, w2, b2, u, actions):
    """One network for every row (the rollout path)."""
    h = np.empty(w1.shape[0], np.float32)
    logits = np.empty(w2.shape[0], np.float64)
    for i in range(x.shape[0]):
        actions[i] = _sample_row(x[i], w1, b1, w2, b2, u[i], h, logits)


@njit(cache=True, error_model="numpy")
def stacked_policy_sample(x, w1t, b1, w2, b2, widths, u, actions):
    """Row i uses network i: weights stacked as (rows, ...) (evaluating trials of different skills together),
    zero-padded to the widest; row i computes only its own ``widths[i]`` hidden units (the padding adds exact
    zeros, so the draw is the same, and a 32-unit skill beside a 96-unit one costs a 32-unit pass).

    The first layer comes transposed, (rows, inputs, hidden): the hidden units then accumulate input by input
    in one vectorizable loop, each unit adding its inputs in the same order as :func:`_sample_row`, so the
    result is the same to the bit."""
    h = np.empty(w1t.shape[2], np.float32)
    logits = np.empty(w2.shape[1], np.float64)
    for i in range(x.shape[0]):
        hidden = widths[i]
        for j in range(hidden):
            h[j] = b1[i, j]
        for k in range(x.shape[1]):
            xk = x[i, k]
            for j in range(hidden):
                h[j] += w1t[i, k, j] * xk
        for j in range(hidden):
            v = h[j]
            h[j] = v if v > 0 else NEGATIVE_SLOPE * v
        actions[i] = _draw(h, w2[i], b2[i], u[i], logits, hidden)


def sample_policy(forward: NumpyForward, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Actions for a batch of states. Categorical: the same draw as ``sample_actions(forward(x), rng)``, in one
    kernel for the paper's network. Gaussian: ``mean + std * N(0, 1)``, unclipped (the environment clips)."""
    if forward.spec.head.kind == "gaussian":
        mean = forward(x)
        std = pm.exp_array(forward.state[LOG_STD].astype(np.float64))
        return (mean + std * pm.standard_normal(rng, mean.shape)).astype(np.float32)
    if not forward.fused:
        return sample_actions(forward(x), rng)
    actions = np.empty(len(x), np.int64)
    _policy_sample(x, forward.w1, forward.b1, forward.w2, forward.b2, rng.random(len(x)), actions)
    return actions


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row from softmax(logits): the plain-numpy reference the fused kernel is tested against."""
    return categorical_draw(logits, rng.random(len(logits)))


def categorical_draw(logits: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One action per row from softmax(logits), with uniform draws ``u``: the rule the fused kernels follow."""
    p = pm.exp_array(np.asarray(logits - logits.max(axis=1, keepdims=True), np.float64))
    cdf = np.cumsum(p, axis=1)
    return np.minimum(((u[:, None] * cdf[:, -1:]) >= cdf).sum(axis=1), logits.shape[1] - 1)


@torch.no_grad()
def copy_into(net: nn.Module, state: dict[str, torch.Tensor | np.ndarray]) -> None:
    """Load ``state`` (tensors or arrays) into ``net`` in place (so existing numpy views stay valid)."""
    for name, p in net.state_dict().items():
        p.copy_(torch.as_tensor(state[name]))


def state_arrays(state: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """A state dict as numpy arrays, to send to another process: a torch tensor pickled to a worker moves to
    shared memory and holds a file descriptor open while it lives, and a few hundred jobs run out of them."""
    return {k: np.asarray(v) for k, v in state.items()}


def state_tensors(state: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """The inverse of :func:`state_arrays`."""
    return {k: torch.from_numpy(v) for k, v in state.items()}


forget_if_changed(sys.modules[__name__], spec_module, pm)  # kernels compile NEGATIVE_SLOPE and pm in
