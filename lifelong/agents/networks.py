"""Actor and critic: input -> fully connected -> LeakyReLU -> fully connected (paper, Section IV)."""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np
import torch
from numba import njit
from torch import nn

from lifelong.arenas.features import PAPER_FEATURES

NEGATIVE_SLOPE = 0.01
HIDDEN_WEIGHT, HIDDEN_BIAS, OUTPUT_WEIGHT, OUTPUT_BIAS = "0.weight", "0.bias", "2.weight", "2.bias"
"""State-dict keys of the two linear layers (``nn.Sequential`` positions 0 and 2): what composition reads."""


def make_network(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    """The paper's two-layer network; the actor has 3 outputs (action logits), the critic 1 (state value)."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.LeakyReLU(NEGATIVE_SLOPE), nn.Linear(hidden, outputs))


def initial_networks(features: Sequence[str], hidden: int, seed: int) -> tuple[nn.Sequential, nn.Sequential]:
    """The (actor, critic) a run with ``seed`` starts from.

    Both are cut from one full-state network per seed: a task-specific network keeps the first-layer columns
    of its features. So every skill trained with one seed shares its hidden units' starting point, whatever
    its representation, which is what weight averaging (methods 1 and 2) and task arithmetic rely on. The
    full network reads the paper's 12 features; a feature of another sensor gets a column drawn from the seed
    and its name alone, so it is the same whatever else is registered.
    """
    generator_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    full = make_network(len(PAPER_FEATURES), hidden, 3), make_network(len(PAPER_FEATURES), hidden, 1)
    torch.random.set_rng_state(generator_state)
    nets = make_network(len(features), hidden, 3), make_network(len(features), hidden, 1)
    with torch.no_grad():
        for role, net, source in zip(("actor", "critic"), nets, full):
            for col, name in enumerate(features):
                net[0].weight[:, col] = (source[0].weight[:, PAPER_FEATURES.index(name)] if name in PAPER_FEATURES
                                         else _extra_column(name, role, hidden, seed))
            net[0].bias.copy_(source[0].bias)
            net[2].load_state_dict(source[2].state_dict())
    return nets


def _extra_column(name: str, role: str, hidden: int, seed: int) -> torch.Tensor:
    """First-layer column of a feature beyond the paper's: uniform in nn.Linear's bound for the full network's
    fan-in, from a generator seeded by the run's seed and the feature's name."""
    generator = torch.Generator().manual_seed(zlib.crc32(f"{seed}/{role}/{name}".encode()))
    bound = 1.0 / math.sqrt(len(PAPER_FEATURES))
    return (torch.rand(hidden, generator=generator, dtype=torch.float32) * 2.0 - 1.0) * bound


def architecture(net: nn.Sequential) -> dict:
    """A JSON-ready description that :func:`from_architecture` rebuilds."""
    first, last = net[0], net[2]
    return {"type": "mlp-leakyrelu", "inputs": first.in_features, "hidden": first.out_features,
            "outputs": last.out_features}


def from_architecture(arch: dict) -> nn.Sequential:
    return make_network(arch["inputs"], arch["hidden"], arch["outputs"])


def state_architecture(state: dict[str, torch.Tensor], template: dict) -> dict:
    """``template`` (a stored architecture) with the input and hidden widths that ``state`` really has."""
    hidden, inputs = state[HIDDEN_WEIGHT].shape
    return {**template, "inputs": int(inputs), "hidden": int(hidden)}


class NumpyForward:
    """The same network evaluated in numpy on views of the torch parameters.

    For a batch of 64 twelve-bit states this is several times faster than a torch call, which matters on the
    rollout path; the views share memory with the parameters, so optimizer steps are seen at once.
    """

    def __init__(self, net: nn.Sequential) -> None:
        self.w1 = net[0].weight.detach().numpy()
        self.b1 = net[0].bias.detach().numpy()
        self.w2 = net[2].weight.detach().numpy()
        self.b2 = net[2].bias.detach().numpy()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = x @ self.w1.T + self.b1
        h = np.maximum(h, NEGATIVE_SLOPE * h)  # LeakyReLU, as the slope is below 1
        return h @ self.w2.T + self.b2


def numpy_actor(arch: dict, state: dict[str, torch.Tensor]) -> NumpyForward:
    """A stored actor (its architecture and state dict) as a numpy forward pass."""
    net = from_architecture(arch)
    copy_into(net, state)
    return NumpyForward(net)


@njit(cache=True, inline="always")
def _sample_row(x, w1, b1, w2, b2, u, h, logits):
    """Actor forward pass for one state and a categorical draw from its softmax (u uniform in [0, 1))."""
    hidden = w1.shape[0]
    for j in range(hidden):
        acc = b1[j]
        for k in range(x.shape[0]):
            acc += w1[j, k] * x[k]
        h[j] = acc if acc > 0 else NEGATIVE_SLOPE * acc
    return _draw(h, w2, b2, u, logits, hidden)


@njit(cache=True, inline="always")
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
        logits[a] = math.exp(logits[a] - top)
        total += logits[a]
    threshold, cumulative = u * total, 0.0
    for a in range(outputs):
        cumulative += logits[a]
        if threshold < cumulative:
            return a
    return outputs - 1


@njit(cache=True)
def _policy_sample(x, w1, b1, w2, b2, u, actions):
    """One network for every row (the rollout path)."""
    h = np.empty(w1.shape[0], np.float32)
    logits = np.empty(w2.shape[0], np.float64)
    for i in range(x.shape[0]):
        actions[i] = _sample_row(x[i], w1, b1, w2, b2, u[i], h, logits)


@njit(cache=True)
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
    """Actions for a batch of states: the same draw as ``sample_actions(forward(x), rng)``, in one kernel."""
    actions = np.empty(len(x), np.int64)
    _policy_sample(x, forward.w1, forward.b1, forward.w2, forward.b2, rng.random(len(x)), actions)
    return actions


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row from softmax(logits): the plain-numpy reference the fused kernel is tested against."""
    z = logits - logits.max(axis=1, keepdims=True)
    p = np.exp(z)
    cdf = np.cumsum(p, axis=1)
    u = rng.random(len(logits))[:, None] * cdf[:, -1:]
    return np.minimum((u > cdf).sum(axis=1), logits.shape[1] - 1)


@torch.no_grad()
def copy_into(net: nn.Sequential, state: dict[str, torch.Tensor | np.ndarray]) -> None:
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
