"""What a training run is asked and gives back, as plain data: the learners' configurations, the budget, the
result. Kept apart from the learners, so that reading a stored skill's configuration, or a command's options,
loads neither torch nor numba (``lifelong report`` imports this, not the learner)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

from lifelong.errors import MAX_COUNT, InputError

if TYPE_CHECKING:
    import torch

ProgressCallback = Callable[[int, int, float], None]
"""Called after each episode with (episode, episodes, episode reward)."""
OPTIMIZERS = ("adam", "rmsprop")
"""The optimizers the hand-written update has (``A2CConfig.optimizer``)."""
GRAD_CLIPS = ("per-network", "joint")
"""How gradients are clipped (``A2CConfig.grad_clip``)."""
WEIGHT_INITS = ("torch", "orthogonal")
"""How a run's first networks are drawn (``A2CConfig.weight_init``): torch's default for ``nn.Linear``, or
Stable-Baselines3's orthogonal initialization (:func:`lifelong.agents.networks.orthogonalize`)."""


@dataclass(frozen=True)
class A2CConfig:
    """Hyperparameters. Defaults follow the paper where it gives them."""

    learner: ClassVar[str] = "a2c"
    """The learner this configuration is for (``lifelong.agents.learners``): a stored skill records it."""

    learning_rate: float = 0.01
    """Step size for actor and critic (paper: 0.01)."""
    entropy_coef: float = 0.03
    """Weight of the entropy bonus (paper's EntropyLossWeight: 0.03)."""
    hidden: int | tuple[int, ...] = 32
    """Width of the hidden layer (the paper does not give it), or a tuple of widths for several hidden layers
    (``(64, 64)``); the networks follow :class:`~lifelong.agents.spec.NetworkSpec`."""
    gamma: float = 0.9
    """Discount. Maintenance rewards are local in time: a 10-step horizon sees a turn's payoff; longer ones
    learned p2 worse at both budgets measured (docs/tasks.md)."""
    n_steps: int = 8
    """Steps each robot takes between updates (n-step returns)."""
    value_coef: float = 0.5
    """Weight of the critic's loss."""
    max_grad_norm: float = 0.5
    """Gradient clipping per network (or of both together: ``grad_clip``)."""
    robots: int = 32
    """Parallel robots in the batched env."""
    optimizer: str = "rmsprop"
    """'rmsprop' (also Stable-Baselines3's A2C default, there with eps 1e-5) or 'adam': RMSprop learns p2 on
    every seed at the quick budget, Adam not (docs/tasks.md)."""
    grad_clip: str = "per-network"
    """'per-network' (every stored skill's: actor and critic each clipped to ``max_grad_norm``) or 'joint'
    (Stable-Baselines3's: both scaled by one factor, so a large critic gradient shrinks the actor's step)."""
    weight_init: str = "torch"
    """How the first networks are drawn: 'torch' (``nn.Linear``'s default, every stored skill's) or
    'orthogonal' (Stable-Baselines3's: orthogonal weights, the actor's output scaled by 0.01, zero biases;
    :func:`~lifelong.agents.networks.orthogonalize`)."""

    def __post_init__(self) -> None:
        """Every field checked here, so that a bad configuration fails where it is written, not in a worker."""
        who = self.learner.upper()  # PPO's settings are checked here too
        layers = self.hidden if isinstance(self.hidden, tuple | list) else (self.hidden,)
        if isinstance(self.hidden, list):
            object.__setattr__(self, "hidden", tuple(self.hidden))
        if not layers or any(isinstance(h, bool) or not isinstance(h, numbers.Integral) or h < 1 for h in layers):
            raise InputError(f"{who} hidden must be a width >= 1 or a tuple of them, got {self.hidden!r}")
        for name in ("n_steps", "robots"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise InputError(f"{who} {name} must be a whole number >= 1, got {value!r}")
        for name in ("learning_rate", "max_grad_norm", "value_coef", "entropy_coef", "gamma"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise InputError(f"{who} {name} must be a finite number, got {value!r}")
        for name in ("learning_rate", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise InputError(f"{who} {name} must be positive, got {getattr(self, name)}")
        for name in ("value_coef", "entropy_coef"):
            if getattr(self, name) < 0:
                raise InputError(f"{who} {name} must be >= 0, got {getattr(self, name)}")
        if not 0 <= self.gamma <= 1:
            raise InputError(f"{who} gamma must be in [0, 1], got {self.gamma}")
        if self.optimizer not in OPTIMIZERS:
            raise InputError(f"{who} optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.grad_clip not in GRAD_CLIPS:
            raise InputError(f"{who} grad_clip must be one of {', '.join(GRAD_CLIPS)}, got {self.grad_clip!r}")
        if self.weight_init not in WEIGHT_INITS:
            raise InputError(f"{who} weight_init must be one of {', '.join(WEIGHT_INITS)}, got {self.weight_init!r}")

    def updates(self, steps: int) -> int:
        """Updates an episode of ``steps`` robot-steps takes: whole rollouts of ``robots x n_steps``, at least
        one, so an episode trains ``updates(steps) * robots * n_steps`` steps, not always ``steps``."""
        return max(1, round(steps / (self.robots * self.n_steps)))

    def trained_steps(self, steps: int) -> int:
        """The robot-steps an episode of ``steps`` trains: :meth:`updates` whole rollouts."""
        return self.updates(steps) * self.robots * self.n_steps

    def stored(self) -> dict:
        """The JSON form a skill stores (and a stored run is matched on): several hidden layers as a list, and the
        learner's name unless it is A2C (whose records are what they were before there were other learners)."""
        record = asdict(self)
        if isinstance(self.hidden, tuple):
            record["hidden"] = list(self.hidden)
        for name, default in (("weight_init", "torch"), ("grad_clip", "per-network")):
            if record[name] == default:  # the default keeps the record every skill had before there was a choice
                del record[name]
        if self.learner != "a2c":
            record["learner"] = self.learner
        return record


@dataclass(frozen=True)
class Budget:
    """Training length in the paper's units: ``episodes`` x ``steps`` robot-steps."""

    episodes: int
    steps: int

    def __post_init__(self) -> None:
        counts = (self.episodes, self.steps)
        if any(isinstance(v, bool) or not isinstance(v, numbers.Integral) or v <= 0 for v in counts):
            raise InputError(f"budget must have whole numbers of episodes > 0 and steps > 0, got {self.episodes!r} x "
                             f"{self.steps!r}")
        if self.episodes * self.steps > MAX_COUNT:
            raise InputError(f"a budget of {self.episodes:,} x {self.steps:,} steps is more than the knowledge base "
                             f"stores for a run ({MAX_COUNT:,} steps)")


class TrainResult(NamedTuple):
    """What a training run returns: pure data, picklable, no database handles."""

    actor: dict[str, torch.Tensor]
    critic: dict[str, torch.Tensor]
    architecture: dict
    episode_rewards: list[float]
    steps: int
    wall_time: float
    machine: str = ""
    """Where it ran: the host, and on Ray the node's id (filled in by the job runner)."""



@dataclass(frozen=True)
class PPOConfig(A2CConfig):
    """PPO's hyperparameters: A2C's, and the four PPO adds. Stable-Baselines3's defaults, except where noted."""

    learner: ClassVar[str] = "ppo"
    learning_rate: float = 3e-4
    entropy_coef: float = 0.0
    n_steps: int = 64
    """Steps each robot takes per rollout: 64 x 32 robots = 2,048 samples, SB3's default rollout with one env
    (SB3 counts 2,048 steps per env)."""
    optimizer: str = "adam"
    """Adam, as SB3, with torch's eps of 1e-8 (SB3 passes 1e-5)."""
    gamma: float = 0.9
    """The e-puck tasks' discount (docs/tasks.md); SB3's default is 0.99."""
    n_epochs: int = 10
    batch_size: int = 64
    clip_range: float = 0.2
    gae_lambda: float = 0.95
    normalize_advantage: bool = True
    """Per minibatch, as SB3."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("n_epochs", "batch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"PPO {name} must be a whole number >= 1, got {value!r}")
        if not (isinstance(self.clip_range, int | float) and 0 < self.clip_range < 1):
            raise InputError(f"PPO clip_range must be in (0, 1), got {self.clip_range!r}")
        if not (isinstance(self.gae_lambda, int | float) and 0 <= self.gae_lambda <= 1):
            raise InputError(f"PPO gae_lambda must be in [0, 1], got {self.gae_lambda!r}")


