"""Evaluating many policies in one batched world: each acts exactly as it would alone."""

import numpy as np

from arenas import FEATURES
from lifelong.agents.networks import architecture, initial_networks
from lifelong.evaluation import RANDOM, Policy, StackedActors, evaluate_trials
from lifelong.tasks import builtin_tasks


class FixedDraws:
    """Stands in for a Generator: hands out the given uniforms."""

    def __init__(self, u):
        self.u = np.asarray(u)

    def random(self, n):
        return self.u[:n]


def policy(features, hidden, seed):
    actor, _ = initial_networks(features, hidden, seed)
    return Policy(actor.state_dict(), architecture(actor), tuple(features))


def test_mixed_features_widths_and_random_act_as_alone():
    policies = [policy(("gL", "gC", "gR"), 32, 1), policy(FEATURES, 32, 2), RANDOM, policy(FEATURES[:8], 96, 3)]
    mixed = StackedActors(policies)
    rng = np.random.default_rng(0)
    for _ in range(200):
        x = rng.integers(0, 2, len(FEATURES)).astype(np.int8)
        u = rng.random(len(policies))
        together = mixed.sample(np.tile(x, (len(policies), 1)), FixedDraws(u))
        for i, p in enumerate(policies):
            alone = int(u[i] * 3) if p.actor is None else StackedActors([p]).sample(x[None], FixedDraws(u[i:i + 1]))[0]
            assert together[i] == alone


def test_explicit_start_seeds_repeat_a_trial():
    actor, _ = initial_networks(FEATURES, 8, 0)
    state = {k: v * 0 for k, v in actor.state_dict().items()}
    state["2.bias"][:] = state["2.bias"].new_tensor([-50.0, 50.0, -50.0])  # always forward: deterministic
    forward = Policy(state, architecture(actor), FEATURES)
    task = builtin_tasks()["p1"]
    result = evaluate_trials([forward] * 3, task.reward_function(), task.arena(), 2, 300, seeds=[7, 8, 7])
    assert result.seeds == [7, 8, 7]
    assert result.per_trial[0] == result.per_trial[2] != result.per_trial[1]
