"""Operators that use the critics the knowledge base stores, and weight matching for skills grown apart.

The paper stores every skill's critic and never uses it. Here each constituent's critic says how the robot
stands on that constituent's own task, and the operators below let that decide the action:

- ``arbitration``: the deficit ``(V_max − V(s)) / (V_max − V_min)`` of each constituent (how far the robot is
  from that constituent's best state, on its own scale) weighs its logits, softly (``softmax(deficit / 0.1)``):
  the constituents most in trouble get the most say, the others still vote, so one skill's trap (p3 turning on
  black for good) is outvoted where the others disagree. ``arbitration-hard`` hands control to the one most in
  trouble.
- ``and-min``: a Boolean-task-algebra AND (Nangue Tasse et al., 2020). With an entropy bonus, a policy is close
  to ``softmax(Q / β)``, so ``Q_i(s, a) ≈ V_i(s) + β log π_i(a | s)``; the AND acts on ``min_i Q_i(s, a)``.
  ``or-max``, its OR, acts on ``max_i Q_i(s, a)``; for an OR, arbitration hands the action to the constituents
  best placed (nearest their best state), since satisfying any one satisfies the OR.
- ``product-of-experts``: ``Σ_i c_i logits_i`` with each expert's weight (its inverse temperature) taken from its
  stored evaluation on its own task, so a weak skill speaks softly.
- ``weight-matching``: method #1 after each constituent's hidden units are permuted to match the first
  constituent's (Ainsworth et al., 2023), for skills that were not trained from one initialization.

The forward pass of the first two is not a network of the usual family, so it is computed exactly on every
binary state of the compound's features (2^F states; a fixed sample of 65,536 beyond 16 features) and distilled
into one: n × hidden units, started from the output ensemble (the mean of the logits), fitted to the target
actions' distribution and values. ``Composed.fidelity`` says how well it took (the share of states whose most
likely action the network keeps). The composed skill is then
stored, evaluated and fine-tuned like every other.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from lifelong.agents.config import A2CConfig
from lifelong.agents.networks import HIDDEN_BIAS, HIDDEN_WEIGHT, OUTPUT_BIAS, OUTPUT_WEIGHT
from lifelong.agents.spec import LOG_STD, linear_keys, torch_mlp
from lifelong.agents.update import adam_step
from lifelong.composition.merge import method_1
from lifelong.composition.registry import Composed, Constituent, Operator, need_two, register_operator
from lifelong.composition.weights import aligned, coefficients_for, stack, widen
from lifelong.errors import InputError
from lifelong.numerics import portable_math as pm
from lifelong.representation import FULL, canonical

STATE_LIMIT = 16
"""Features up to which every binary state is enumerated."""
SAMPLED_STATES = 65_536
SOFT_TEMPERATURE = 0.1
"""Of the soft arbitration's softmax over deficits in [0, 1]."""
ENTROPY_BETA = A2CConfig.entropy_coef
"""β of ``Q ≈ V + β log π`` for a constituent that records no entropy weight of its own: the learner's
default. Each constituent's own (``Constituent.entropy_coef``, read from its stored configuration) comes first."""
SCALE_RATIO = 10.0
"""Critics whose value ranges differ by more than this factor are on different reward scales."""
DISTILL_STEPS = 400
DISTILL_BATCH = 4_096
"""States per distillation step: all of them up to 12 features (the paper's tasks, whose compositions this
leaves exactly as they were), a seeded minibatch beyond, which keeps an AND of six skills over 15 features to
seconds rather than a minute."""


def binary_states(width: int) -> torch.Tensor:
    """Every binary state of ``width`` features, or a fixed sample of them beyond ``STATE_LIMIT``."""
    if width <= STATE_LIMIT:
        codes = np.arange(2**width)[:, None]
        return torch.from_numpy(((codes >> np.arange(width)[::-1]) & 1).astype(np.float32))
    rng = np.random.default_rng(0)
    return torch.from_numpy(rng.integers(0, 2, (SAMPLED_STATES, width)).astype(np.float32))


_mlp = torch_mlp
"""A constituent's forward pass from its state dict, at any depth."""


class _Outputs:
    """Every constituent's logits and values on every state of the compound's features."""

    def __init__(self, parts: Sequence[Constituent]) -> None:
        # one thread, before the first large tensor: tiny networks gain nothing from threads, and a process
        # whose OpenMP pool has started cannot safely fork the workers that compose in parallel
        torch.set_num_threads(1)
        self.features = canonical(f for p in parts for f in p.features)
        self.states = binary_states(len(self.features))
        with torch.no_grad():
            inputs = [self.states[:, [self.features.index(f) for f in p.features]] for p in parts]
            self.logits = torch.stack([_mlp(p.actor, x) for p, x in zip(parts, inputs)])  # (n, S, 3)
            self.values = torch.stack([_mlp(p.critic, x)[:, 0] for p, x in zip(parts, inputs)])  # (n, S)

    def deficits(self) -> torch.Tensor:
        """(n, S): how far each constituent's critic puts the robot from its best state, in [0, 1]."""
        top, bottom = self.values.max(dim=1, keepdim=True).values, self.values.min(dim=1, keepdim=True).values
        return (top - self.values) / (top - bottom).clamp_min(1e-9)


def check_critic_scales(parts: Sequence[Constituent], name: str) -> None:
    """Refuse critics on different reward scales: a value-based operator compares them."""
    out = _Outputs(parts)
    spans = (out.values.max(dim=1).values - out.values.min(dim=1).values).tolist()
    if min(spans) <= 0 or max(spans) / min(spans) > SCALE_RATIO:
        raise InputError(f"method {name} compares the constituents' critics, and theirs span "
                         f"{', '.join(f'{s:.3g}' for s in spans)}: more than {SCALE_RATIO:g}x apart, so their "
                         "rewards are on different scales (or a critic is constant). Use method 1, 2 or ensemble")


class _Adam:
    """``torch.optim.Adam`` for the student's tensors, through the learner's own step
    (:func:`lifelong.agents.update.adam_step`), so that a distillation gives the same bits on every CPU."""

    def __init__(self, tensors: Sequence[torch.Tensor], lr: float) -> None:
        self.tensors, self.lr, self.steps = list(tensors), lr, 0
        self.moments = [(np.zeros(t.numel(), np.float32), np.zeros(t.numel(), np.float32)) for t in self.tensors]

    def zero_grad(self) -> None:
        for t in self.tensors:
            t.grad = None

    def step(self) -> None:
        self.steps += 1
        for t, (m, v) in zip(self.tensors, self.moments):
            grad = np.ascontiguousarray(t.grad.numpy()).reshape(-1)
            adam_step(t.detach().numpy().reshape(-1), grad, m, v, self.steps, self.lr)


def _distill(parts: Sequence[Constituent], out: _Outputs, target_logits: torch.Tensor,
             target_values: torch.Tensor) -> tuple[dict, dict, float]:
    """One network of the usual family fitted to the target distribution and values on every state; returns
    (actor, critic, share of states whose most likely action the student keeps)."""
    torch.set_num_threads(1)  # tiny tensors: threads only add overhead, and results depend on their count
    start = aligned(parts, None, stack)  # the output ensemble: already the mean of the constituents' logits
    generator = torch.Generator().manual_seed(0)

    def trainable(state: dict) -> dict:  # a tiny seeded nudge: a constituent with a zero layer still learns
        return {k: (v + 1e-3 * torch.randn(v.shape, generator=generator)).requires_grad_(True)
                for k, v in state.items()}

    actor, critic = trainable(start.actor), trainable(start.critic)
    optimizer = _Adam([*actor.values(), *critic.values()], lr=0.01)
    target = torch.softmax(target_logits, dim=1)
    scale = target_values.abs().mean().clamp_min(1e-6)
    states = len(out.states)
    for _ in range(DISTILL_STEPS):
        optimizer.zero_grad()
        rows = slice(None) if states <= DISTILL_BATCH else torch.randint(states, (DISTILL_BATCH,), generator=generator)
        x = out.states[rows]
        log_p = torch.log_softmax(_mlp(actor, x), dim=1)
        value_error = (_mlp(critic, x)[:, 0] - target_values[rows]) / scale
        loss = -(target[rows] * log_p).sum(dim=1).mean() + (value_error**2).mean()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        agree = (_mlp(actor, out.states).argmax(1) == target_logits.argmax(1)).float().mean().item()
    return {k: v.detach() for k, v in actor.items()}, {k: v.detach() for k, v in critic.items()}, agree


def _composed_by_distillation(parts, coefficients, target, kind: str = "and") -> Composed:
    need_two(parts)
    coef = torch.tensor(coefficients_for(len(parts), coefficients))
    out = _Outputs(parts)
    logits, _ = target(out, coef)
    if kind == "or":  # an OR's reward is the max of the parts': its value is (BTA) the max of theirs
        values = (coef[:, None] * len(coef) * out.values).max(dim=0).values
    else:  # an AND's reward is the mean of the parts'
        values = (coef[:, None] * out.values).sum(0) / coef.sum()
    actor, critic, agree = _distill(parts, out, logits, values)
    return Composed(actor, critic, out.features, tuple(coef.tolist()), fidelity=agree)


def arbitration(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None,
                hard: bool = False, kind: str = "and") -> Composed:
    """The constituents most in trouble by their own critics get the most say (``coefficients`` scale each
    one's deficit before the softmax; default equal). For an OR (``kind="or"``) the mirror: those best placed
    (``1 − deficit``, nearest their best state), since satisfying any one satisfies the OR."""
    def target(out: _Outputs, coef: torch.Tensor):
        deficit = out.deficits()
        score = (deficit if kind == "and" else 1.0 - deficit) * (coef[:, None] * len(coef))
        if hard:
            weights = torch.nn.functional.one_hot(score.argmax(0), len(coef)).T.float()
        else:
            weights = torch.softmax(score / SOFT_TEMPERATURE, dim=0)  # (n, S)
        return (weights[..., None] * out.logits).sum(0), weights

    return _composed_by_distillation(parts, coefficients, target, kind)


def hard_arbitration(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    return arbitration(parts, coefficients, hard=True)


def or_arbitration(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    return arbitration(parts, coefficients, kind="or")


def hard_or_arbitration(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    return arbitration(parts, coefficients, hard=True, kind="or")


def _soft_q(parts: Sequence[Constituent], coefficients: Sequence[float] | None, kind: str) -> Composed:
    """Act on ``min_i`` (AND) or ``max_i`` (OR) of ``Q_i(s, a) ≈ V_i(s) + β log π_i(a | s)`` (coefficients
    scale each Q_i)."""
    betas = _betas(parts)
    one = len(set(betas)) == 1  # every skill of one learner: β a scalar, exactly as the operator was first written
    beta = betas[0] if one else torch.tensor(betas)[:, None, None]
    temperature = betas[0] if one else sum(betas) / len(betas)

    def target(out: _Outputs, coef: torch.Tensor):
        q = out.values[..., None] + beta * torch.log_softmax(out.logits, dim=2)
        q = q * (coef[:, None, None] * len(coef))
        return (q.min(dim=0) if kind == "and" else q.max(dim=0)).values / temperature, None

    return _composed_by_distillation(parts, coefficients, target, kind)


def and_min(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Boolean-task-algebra AND: act on ``min_i Q_i(s, a)``."""
    return _soft_q(parts, coefficients, "and")


def or_max(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Boolean-task-algebra OR: act on ``max_i Q_i(s, a)``; its value is ``max_i V_i``."""
    return _soft_q(parts, coefficients, "or")


def product_of_experts(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """``Σ_i c_i logits_i`` (and the critics' mean): exact, one wide network. ``c_i`` are the inverse
    temperatures; the library calibrates them from stored evaluations when none are given."""
    need_two(parts)
    if coefficients is None:
        raise InputError("product-of-experts needs one inverse temperature per constituent; the library takes "
                         "them from stored evaluations (Library.compose), or give --weights")
    coef = coefficients_for(len(parts), coefficients)
    target = canonical(f for p in parts for f in p.features)
    actors = [widen(p.actor, p.features, target) for p in parts]
    critics = [widen(p.critic, p.features, target) for p in parts]
    mean = tuple(1.0 / len(parts) for _ in parts)
    actor = gaussian_product(actors, coef) if LOG_STD in actors[0] else stack(actors, coef)
    return Composed(actor, stack(critics, mean), target, coef)


def gaussian_product(actors: Sequence[dict[str, torch.Tensor]], coefficients: Sequence[float]) -> dict:
    """The product of Gaussian experts, each raised to its power ``c_i``: a Gaussian whose precision is
    ``Σ c_i / σ_i²`` and whose mean is the precision-weighted mean ``Σ (c_i / σ_i²) μ_i / Σ (c_j / σ_j²)``. The
    log-stds are state-independent, so the weights are constants: one wide network whose output rows are the
    constituents' means scaled per action dimension, exactly."""
    # (n, dim); exp and log as the simulator's (lifelong.numerics.portable_math)
    precision = torch.from_numpy(np.stack([
        c * pm.exp_array(-2.0 * np.asarray(a[LOG_STD], np.float64)) for c, a in zip(coefficients, actors)]))
    share = (precision / precision.sum(0)).float()
    out = stack(actors, [1.0] * len(actors))
    weight, bias = linear_keys(actors[0])[-1]
    out[weight] = torch.cat([share[i][:, None] * a[weight] for i, a in enumerate(actors)], 1)
    out[bias] = sum(share[i] * a[bias] for i, a in enumerate(actors))
    out[LOG_STD] = torch.from_numpy(-0.5 * pm.log_array(precision.sum(0).numpy())).float()
    return out


REWARD_FLOOR, REWARD_CEILING = -1.0, 0.25
"""The shared reward range of the built-in primitives (docs/tasks.md): where stored scores are placed to get
an expert's confidence."""


def confidence(mean_reward_per_step: float) -> float:
    """An expert's inverse temperature from its evaluated reward per step: its place in the shared range,
    floored at 0.05 so that no expert is silenced."""
    return float(np.clip((mean_reward_per_step - REWARD_FLOOR) / (REWARD_CEILING - REWARD_FLOOR), 0.05, 1.0))


def match_hidden_units(reference: Constituent, other: Constituent) -> Constituent:
    """``other`` with its hidden units permuted to best match ``reference``'s, separately for the actor and the
    critic: the assignment maximises the summed inner products of each unit's incoming weights (by feature
    name), bias and outgoing weights. A permutation leaves the network's function unchanged."""
    from scipy.optimize import linear_sum_assignment  # imported here: at the top it cost every CLI start 0.2 s

    if any(len(linear_keys(net)) != 2 for net in (reference.actor, other.actor, reference.critic, other.critic)):
        raise InputError("weight matching permutes the units of one hidden layer; these skills have several "
                         "(choose method 1, 2 or ensemble)")
    target = canonical([*reference.features, *other.features])
    permuted = []
    for ref, mine in ((reference.actor, other.actor), (reference.critic, other.critic)):
        a, b = widen(ref, reference.features, target), widen(mine, other.features, target)
        if a[HIDDEN_WEIGHT].shape[0] != b[HIDDEN_WEIGHT].shape[0]:
            raise InputError("weight matching needs one hidden width; these skills differ (choose --method ensemble)")

        def units(s: dict) -> torch.Tensor:
            return torch.cat([s[HIDDEN_WEIGHT], s[HIDDEN_BIAS][:, None], s[OUTPUT_WEIGHT].T], dim=1)

        similarity = units(a) @ units(b).T
        _, order = linear_sum_assignment(-similarity.numpy())
        permuted.append({HIDDEN_WEIGHT: mine[HIDDEN_WEIGHT][order], HIDDEN_BIAS: mine[HIDDEN_BIAS][order],
                         OUTPUT_WEIGHT: mine[OUTPUT_WEIGHT][:, order], OUTPUT_BIAS: mine[OUTPUT_BIAS]})
    return Constituent(permuted[0], permuted[1], other.features, other.init)


def weight_matching(parts: Sequence[Constituent], coefficients: Sequence[float] | None = None) -> Composed:
    """Method #1 after matching every constituent's hidden units to the first's."""
    need_two(parts)
    matched = [parts[0], *(match_hidden_units(parts[0], p) for p in parts[1:])]
    return method_1(matched, coefficients)


def _betas(parts: Sequence[Constituent]) -> list[float]:
    """Each constituent's β of ``Q ≈ V + β log π``: the entropy weight it was trained with."""
    return [ENTROPY_BETA if p.entropy_coef is None else float(p.entropy_coef) for p in parts]


def _soft_q_check(name: str):
    def check(parts: Sequence[Constituent]) -> None:
        if min(_betas(parts)) <= 0:
            raise InputError(f"{name} reads each constituent's policy as softmax(Q / β), β its entropy weight; a "
                             "skill trained without an entropy bonus (entropy_coef 0, PPO's default) has no such "
                             "reading")
        check_critic_scales(parts, name)
    return check


def value_operator_check(name: str):
    def check(parts: Sequence[Constituent]) -> None:
        check_critic_scales(parts, name)
    return check


DISTILLS = ("it distils its target policy over every state of the binary feature vector, and a continuous robot's "
            "features are not binary")

for _op in (
    Operator("arbitration", "arbitration", arbitration, FULL, "the constituents most in trouble by their own "
             "critics get the most say over the action (soft; for an OR, those best placed), distilled into one "
             "network", same_architecture=False, check=value_operator_check("arbitration"), gaussian=DISTILLS,
             or_function=or_arbitration),
    Operator("arbitration-hard", "arbitration-hard", hard_arbitration, FULL, "the constituent most in trouble "
             "by its own critic decides the action (for an OR, the one best placed), distilled into one network",
             same_architecture=False, check=value_operator_check("arbitration-hard"), gaussian=DISTILLS,
             or_function=hard_or_arbitration),
    Operator("and-min", "and-min", and_min, FULL, "Boolean-task-algebra AND: act on min over constituents of "
             "V + β log π, distilled into one network", same_architecture=False, same_learner=True,
             check=_soft_q_check("and-min"), gaussian=DISTILLS, compounds=("and",),
             refusal="it is Boolean task algebra's AND (a min over the constituents' Q); an OR is their max: use "
                     "--method or-max"),
    Operator("or-max", "or-max", or_max, FULL, "Boolean-task-algebra OR: act on max over constituents of "
             "V + β log π, distilled into one network", same_architecture=False, same_learner=True,
             check=_soft_q_check("or-max"), gaussian=DISTILLS, compounds=("or",),
             refusal="it is Boolean task algebra's OR (a max over the constituents' Q); an AND is their min: use "
                     "--method and-min"),
    Operator("product-of-experts", "poe", product_of_experts, FULL, "the constituents' logits summed, each "
             "weighted by its confidence from its stored evaluation", same_architecture=False,
             calibrated=True),
    Operator("weight-matching", "m1-matched", weight_matching, FULL, "method #1 after permuting each skill's "
             "hidden units to match the first's, for skills not trained from one initialization", averages=True,
             gaussian="it permutes the units of one hidden layer, and these skills' networks are deeper"),
):
    register_operator(_op)

