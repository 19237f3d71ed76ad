"""The network a skill is, written once: its input width, hidden layers, activation and head.

Everything that runs a network derives from a :class:`NetworkSpec`: the torch module (whose state dict is the
stored form), the numpy forward of evaluation, the hand-written update's forward and backward
(:mod:`lifelong.agents.update`), and the composition operators. The paper's network is
``NetworkSpec(12, (32,), categorical(3))`` for the actor and ``NetworkSpec(12, (32,), value())`` for the
critic, whose state-dict keys (``0.weight``, ``0.bias``, ``2.weight``, ``2.bias``) are those every stored
skill has, so old skills load and score exactly as before.

Heads:
- ``categorical(n)``: n logits, a softmax policy over n discrete actions.
- ``gaussian(dim, low, high)``: a diagonal Gaussian over ``dim`` continuous actions, its mean the network's
  output and its log-std a state-independent parameter (``log_std``), as Stable-Baselines3's; a sampled
  action is clipped to [low, high] by the environment, the update sees the unclipped one.
- ``value()``: one output, a critic's state value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import torch
from torch import nn

from lifelong.agents.torch_activation import leaky_relu
from lifelong.agents.torch_linear import linear
from lifelong.errors import InputError
from lifelong.numerics import portable_math as pm
from lifelong.numerics.linalg import affine

NEGATIVE_SLOPE = 0.01
"""LeakyReLU's slope for negative inputs (torch's default)."""
ACTIVATIONS = ("leaky_relu", "tanh")
HeadKind = Literal["categorical", "gaussian", "value"]
LOG_STD = "log_std"
"""State-dict key of a Gaussian head's log-std parameter."""


@dataclass(frozen=True)
class Head:
    """What a network's last layer means (see the module docstring)."""

    kind: HeadKind
    size: int
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()
    log_std_init: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("categorical", "gaussian", "value"):
            raise InputError(f"a head is categorical, gaussian or value, got {self.kind!r}")
        if isinstance(self.size, bool) or not isinstance(self.size, int) or self.size < 1:
            raise InputError(f"a {self.kind} head needs at least 1 output, got {self.size!r}")
        if self.kind == "gaussian":
            if len(self.low) != self.size or len(self.high) != self.size:
                raise InputError(f"a gaussian head of {self.size} actions needs {self.size} low and high bounds, "
                                 f"got {len(self.low)} and {len(self.high)}")
            if not all(math.isfinite(lo) and math.isfinite(hi) and lo < hi for lo, hi in zip(self.low, self.high)):
                raise InputError(f"a gaussian head's bounds must be finite with low < high, got {self.low} and "
                                 f"{self.high}")
        elif self.low or self.high:
            raise InputError(f"only a gaussian head has action bounds, not a {self.kind} one")


def categorical(actions: int) -> Head:
    return Head("categorical", actions)


def gaussian(dim: int, low: Sequence[float], high: Sequence[float], log_std_init: float = 0.0) -> Head:
    return Head("gaussian", dim, tuple(float(v) for v in low), tuple(float(v) for v in high), float(log_std_init))


def value() -> Head:
    return Head("value", 1)


class Network(nn.Sequential):
    """The torch module of a spec: Linear, activation, ..., Linear; a Gaussian head adds ``log_std``."""

    def __init__(self, spec: NetworkSpec) -> None:
        widths = (spec.inputs, *spec.hidden)
        layers: list[nn.Module] = []
        for fan_in, fan_out in zip(widths, widths[1:]):
            layers += [nn.Linear(fan_in, fan_out), _activation_module(spec.activation)]
        layers.append(nn.Linear(widths[-1], spec.head.size))
        super().__init__(*layers)
        self.spec = spec
        if spec.head.kind == "gaussian":
            self.register_parameter(LOG_STD, nn.Parameter(torch.full((spec.head.size,), spec.head.log_std_init)))


def _activation_module(name: str) -> nn.Module:
    return nn.LeakyReLU(NEGATIVE_SLOPE) if name == "leaky_relu" else nn.Tanh()


@dataclass(frozen=True)
class NetworkSpec:
    """An MLP of any depth: ``inputs`` features, ``hidden`` units per hidden layer, ``activation`` between the
    layers, and a ``head``."""

    inputs: int
    hidden: tuple[int, ...] = (32,)
    head: Head = field(default_factory=value)
    activation: str = "leaky_relu"

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(self.hidden))
        if isinstance(self.inputs, bool) or not isinstance(self.inputs, int) or self.inputs < 1:
            raise InputError(f"a network needs at least 1 input, got {self.inputs!r}")
        if not self.hidden:
            raise InputError("a network needs at least one hidden layer")
        bad = [h for h in self.hidden if isinstance(h, bool) or not isinstance(h, int) or h < 1]
        if bad:
            raise InputError(f"every hidden layer needs at least 1 unit, got {list(self.hidden)}")
        if self.activation not in ACTIVATIONS:
            raise InputError(f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}")

    # --- the layers, by name ------------------------------------------------------------------------------

    @property
    def depth(self) -> int:
        """Linear layers: the hidden ones and the output."""
        return len(self.hidden) + 1

    def weight(self, layer: int) -> str:
        """State-dict key of linear layer ``layer``'s weight (``0.weight``, ``2.weight``, ...); -1 is the output."""
        return f"{2 * (layer % self.depth)}.weight"

    def bias(self, layer: int) -> str:
        return f"{2 * (layer % self.depth)}.bias"

    def keys(self) -> list[str]:
        """Every state-dict key, in the module's parameter order."""
        keys = [k for layer in range(self.depth) for k in (self.weight(layer), self.bias(layer))]
        return keys + ([LOG_STD] if self.head.kind == "gaussian" else [])

    def shapes(self) -> dict[str, tuple[int, ...]]:
        widths = (self.inputs, *self.hidden, self.head.size)
        out: dict[str, tuple[int, ...]] = {}
        for layer in range(self.depth):
            out[self.weight(layer)] = (widths[layer + 1], widths[layer])
            out[self.bias(layer)] = (widths[layer + 1],)
        if self.head.kind == "gaussian":
            out[LOG_STD] = (self.head.size,)
        return out

    # --- building and describing --------------------------------------------------------------------------

    def module(self) -> Network:
        return Network(self)

    def with_inputs(self, inputs: int) -> NetworkSpec:
        return NetworkSpec(inputs, self.hidden, self.head, self.activation)

    def with_hidden(self, hidden: Sequence[int]) -> NetworkSpec:
        return NetworkSpec(self.inputs, tuple(hidden), self.head, self.activation)

    def to_dict(self) -> dict:
        """The stored architecture. The paper's network keeps the form skills have always been stored in."""
        if self.hidden and len(self.hidden) == 1 and self.activation == "leaky_relu" and self.head.kind != "gaussian":
            return {"type": "mlp-leakyrelu", "inputs": self.inputs, "hidden": self.hidden[0],
                    "outputs": self.head.size}
        head = {"kind": self.head.kind, "size": self.head.size}
        if self.head.kind == "gaussian":
            head |= {"low": list(self.head.low), "high": list(self.head.high), "log_std_init": self.head.log_std_init}
        return {"type": "mlp", "inputs": self.inputs, "hidden": list(self.hidden), "activation": self.activation,
                "head": head}

    @classmethod
    def from_dict(cls, arch: dict, role: HeadKind | None = None) -> NetworkSpec:
        """A stored architecture's spec; the old form (``mlp-leakyrelu``) names no head, so ``role`` does: an
        actor of the old form is categorical, a critic a value."""
        try:
            if arch.get("type") == "mlp-leakyrelu":
                outputs = int(arch["outputs"])
                head = value() if (role == "value" or (role is None and outputs == 1)) else categorical(outputs)
                return cls(int(arch["inputs"]), (int(arch["hidden"]),), head)
            if arch.get("type") == "mlp":
                h = arch["head"]
                head = Head(h["kind"], int(h["size"]), tuple(h.get("low", ())), tuple(h.get("high", ())),
                            float(h.get("log_std_init", 0.0)))
                return cls(int(arch["inputs"]), tuple(int(v) for v in arch["hidden"]), head, arch["activation"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"a stored architecture is malformed ({exc!r}): {arch}") from None
        raise InputError(f"unknown network architecture type {arch.get('type')!r}")

    @classmethod
    def of_state(cls, state: dict[str, torch.Tensor | np.ndarray], template: NetworkSpec) -> NetworkSpec:
        """``template`` with the input and hidden widths that ``state`` really has (a composition may widen
        them)."""
        widths = [tuple(state[template.weight(layer)].shape) for layer in range(template.depth)]
        return NetworkSpec(int(widths[0][1]), tuple(int(w[0]) for w in widths[:-1]), template.head,
                           template.activation)

    # --- numpy forward (evaluation, composition, the update) ----------------------------------------------

    def forward(self, state: dict[str, np.ndarray | torch.Tensor], x: np.ndarray) -> np.ndarray:
        """The network's output (logits, mean or value) for a batch ``x``, in numpy."""
        h = np.asarray(x, dtype=np.float32)
        for layer in range(self.depth):
            h = affine(h, np.asarray(state[self.weight(layer)]), np.asarray(state[self.bias(layer)]))
            if layer < self.depth - 1:
                h = activate(self.activation, h)
        return h

    def torch_forward(self, state: dict[str, torch.Tensor], x: torch.Tensor) -> torch.Tensor:
        """The same in torch (differentiable: distillation and the reference step of the tests)."""
        h = x
        for layer in range(self.depth):
            h = linear(h, state[self.weight(layer)]) + state[self.bias(layer)]
            if layer < self.depth - 1:
                h = leaky_relu(h, NEGATIVE_SLOPE) if self.activation == "leaky_relu" \
                    else torch.tanh(h)
        return h


def linear_keys(state: dict) -> list[tuple[str, str]]:
    """(weight, bias) keys of a state dict's linear layers in order (``0.*``, ``2.*``, ...): its depth, read
    from the weights alone."""
    keys = []
    while f"{2 * len(keys)}.weight" in state:
        keys.append((f"{2 * len(keys)}.weight", f"{2 * len(keys)}.bias"))
    return keys


def torch_mlp(state: dict[str, torch.Tensor], x: torch.Tensor) -> torch.Tensor:
    """A LeakyReLU network's output from its state dict alone, at any depth (composition's forward)."""
    layers = linear_keys(state)
    h = x
    for i, (w, b) in enumerate(layers):
        h = linear(h, state[w]) + state[b]
        if i < len(layers) - 1:
            h = leaky_relu(h, NEGATIVE_SLOPE)
    return h


def activate(name: str, z: np.ndarray) -> np.ndarray:
    """The activation in numpy (LeakyReLU as ``max(z, slope z)``, exact since the slope is below 1)."""
    return np.maximum(z, NEGATIVE_SLOPE * z) if name == "leaky_relu" else pm.tanh_array(z).astype(z.dtype)


def paper_actor(inputs: int, hidden: int = 32, actions: int = 3) -> NetworkSpec:
    """The paper's actor: one LeakyReLU hidden layer, a softmax over the e-puck's three actions."""
    return NetworkSpec(inputs, (hidden,), categorical(actions))


def paper_critic(inputs: int, hidden: int = 32) -> NetworkSpec:
    return NetworkSpec(inputs, (hidden,), value())
