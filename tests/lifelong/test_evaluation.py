"""Evaluating many policies in one batched world: each acts exactly as it would alone."""

import numpy as np
from lifelong.arenas import FEATURES
from lifelong.arenas.robot_world import make_world

from lifelong.agents.networks import architecture, initial_networks
from lifelong.measure.trials import RANDOM, GaussianActors, Policy, StackedActors, TrialDraws, evaluate_trials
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


def test_a_trial_scores_the_same_in_any_batch():
    """A trial depends on its policy and seed only: alone, beside other skills or the random policy, at any
    position (so a test phase can be split across processes without changing a number)."""
    task = builtin_tasks()["C4"]
    a, b = policy(FEATURES, 16, 0), policy(("c",), 8, 1)
    alone = evaluate_trials([a, RANDOM], task.reward_function(), task.arena(), 2, 200, seeds=[5, 3]).per_trial
    mixed = evaluate_trials([b, RANDOM, a, b, RANDOM], task.reward_function(), task.arena(), 2, 200,
                            seeds=[6, 4, 5, 9, 3]).per_trial
    only_random = evaluate_trials([RANDOM], task.reward_function(), task.arena(), 2, 200, seeds=[3]).per_trial
    assert mixed[2] == alone[0] and mixed[4] == alone[1] == only_random[0]
    assert mixed[0] != mixed[3]  # other seeds, other draws
    # discrete skills always draw from their softmax: --actions drawn changes nothing on the e-puck
    drawn = evaluate_trials([a, RANDOM], task.reward_function(), task.arena(), 2, 200, seeds=[5, 3],
                            deterministic=False).per_trial
    assert drawn == alone


def test_trial_draws_are_keyed_by_seed_alone():
    together, alone = TrialDraws([1, 2]), TrialDraws([2])
    rows = np.array([together.random(2) for _ in range(TrialDraws.BLOCK + 5)])
    assert np.array_equal(rows[:, 1], [alone.random(1)[0] for _ in range(len(rows))])
    assert not np.array_equal(rows[:, 0], rows[:, 1]) and ((rows >= 0) & (rows < 1)).all()


def test_a_gaussian_trial_scores_the_same_in_any_batch():
    """The Burger's skills act by their means, LeakyReLU ones stacked in one kernel and others one pass each:
    a trial scores as alone beside skills of other shapes, other features, another activation and the random
    policy."""
    from lifelong.arenas import load_arena

    from lifelong.agents.spec import gaussian
    from lifelong.profiles.burger import TEST_ARENA

    task = builtin_tasks("turtlebot3-burger")["B4"]
    world = load_arena(TEST_ARENA)
    features = make_world(world, 1).features

    def burger(names, hidden, seed, activation="leaky_relu"):
        actor, _ = initial_networks(names, hidden, seed, head=gaussian(2, [-1, -1], [1, 1]), activation=activation)
        return Policy(actor.state_dict(), architecture(actor), tuple(names), "turtlebot3-burger")

    a, b = burger(features, (16, 16), 0), burger(features[::2], (16, 16), 1)
    c, d = burger(features, 8, 2), burger(features, (16, 16), 3, activation="tanh")
    reward = task.reward_function()
    def run(policies, seeds, deterministic):
        return evaluate_trials(policies, reward, world, 2, 150, seeds=seeds, deterministic=deterministic).per_trial

    for drawn in (False, True):
        alone = run([a], [5], not drawn)
        mixed = run([b, RANDOM, a, c, d, a, b], [6, 4, 5, 9, 3, 8, 7], not drawn)
        assert mixed[2] == alone[0]
        assert [run([p], [s], not drawn)[0] for p, s in ((b, 6), (c, 9), (d, 3))] == [mixed[0], mixed[3], mixed[4]]
        assert run([RANDOM], [4], not drawn)[0] == mixed[1]
        assert mixed[2] != mixed[5]  # other seeds, other starts
    assert run([a], [5], False) != run([a], [5], True)  # drawn, not the mean


def test_drawn_gaussian_actions_are_the_mean_plus_the_skills_own_noise():
    from lifelong.agents.spec import LOG_STD, gaussian

    actor, _ = initial_networks(("l0", "l1"), 4, 0, head=gaussian(2, [-1, -1], [1, 1]))
    state = {k: v * 0 for k, v in actor.state_dict().items()}
    state["2.bias"][:] = state["2.bias"].new_tensor([0.2, -0.1])
    state[LOG_STD][:] = state[LOG_STD].new_tensor(np.log([0.3, 0.05]))
    skill = Policy(state, architecture(actor), ("l0", "l1"), "turtlebot3-burger")
    actors = GaussianActors([skill, RANDOM], ("l0", "l1"), 2, deterministic=False)
    draws = TrialDraws([1, 2])
    actions = np.array([actors.sample(np.zeros((2, 2), np.float32), draws) for _ in range(20_000)])
    np.testing.assert_allclose(actions[:, 0].mean(axis=0), [0.2, -0.1], atol=0.01)
    np.testing.assert_allclose(actions[:, 0].std(axis=0), [0.3, 0.05], rtol=0.03)
    assert actions[:, 1].min() >= -1 and actions[:, 1].max() <= 1 and actions[:, 1].std() > 0.5  # uniform
