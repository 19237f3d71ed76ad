"""Why C2 (follow the blue robot AND avoid black) is not really compound in Test_Arena_4: a measurement.

The blue robot drives over black floor as if it were not there. A follower that keeps off black loses it, and
with one camera bit it takes long to find it again; a follower that goes along pays for the black floor. This
script scores, on C2's reward in Test_Arena_4 and on the same seeds:

- p2 alone and p3 alone (skills trained in their scaffolds), and a random policy;
- "switch": p3's skill while a ground sensor sees black, p2's otherwise (the behaviour C2 asks for);
- two privileged experts that read the blue robot's true bearing (examples/p2_expert.py), identical but for
  one rule: the second turns away from black. Neither avoids obstacles; what matters is their difference;
- C2 learned from scratch in Test_Arena_2 (its training arena), and p2's skill fine-tuned on C2 there.

Run: python examples/c2_tradeoff.py [--episodes 50] [--steps 20000] [--seeds 2] [--test-steps 10000]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from arenas import EPuckVectorEnv
from lifelong import A2C, Budget, builtin_tasks
from lifelong.agents.networks import NumpyForward, copy_into, from_architecture, sample_policy
from lifelong.experiments import SCALES
from lifelong.representation import FULL, features_for

TEST_ARENA, TRIALS, TEST_SEED = "Test_Arena_4", 10, 20_000
CONFIG = SCALES["paper"].config  # the paper scale's hyperparameters


def train(job: tuple[str, int, int, int, dict | None]) -> dict:
    """Train ``task`` in its training arena, from scratch or from ``start`` (a skill of the same features)."""
    import torch

    torch.set_num_threads(1)
    name, seed, episodes, steps, start = job
    task = builtin_tasks()[name]
    init = None if start is None else (start["actor"], start["critic"])
    result = A2C(task.reward_function(), task.arena(), features_for(FULL, task.features), CONFIG, seed=seed,
                 init=init).learn(Budget(episodes, steps))
    return {"actor": result.actor, "critic": result.critic, "architecture": result.architecture}


def actor(skill: dict) -> NumpyForward:
    net = from_architecture(skill["architecture"])
    copy_into(net, skill["actor"])
    return NumpyForward(net)


def expert(env: EPuckVectorEnv, obs: np.ndarray, avoid_black: bool) -> np.ndarray:
    """Turn towards the blue robot's true bearing, drive when facing it; optionally turn away from black."""
    world = env.world
    to_blue = world.blue - world.poses[:, :2]
    bearing = (np.arctan2(to_blue[:, 1], to_blue[:, 0]) - world.poses[:, 2] + np.pi) % (2 * np.pi) - np.pi
    actions = np.where(np.abs(bearing) < 0.15, 1, np.where(bearing > 0, 0, 2))
    if avoid_black:
        left, centre, right = obs[:, 8], obs[:, 9], obs[:, 10]
        actions = np.where(right > 0, 0, np.where((left > 0) | (centre > 0), 2, actions))
    return actions


def switch(follow: NumpyForward, avoid: NumpyForward):
    """The avoid skill's action while a ground sensor sees black, the follow skill's otherwise."""
    def choose(env: EPuckVectorEnv, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        on_black = obs[:, 8:11].any(axis=1)
        return np.where(on_black, sample_policy(avoid, obs, rng), sample_policy(follow, obs, rng))
    return choose


def score(choose, steps: int) -> float:
    """Mean reward per step on C2's reward in the test arena, TRIALS robots from the same seeds."""
    env = EPuckVectorEnv(TRIALS, TEST_ARENA, reward_fn=builtin_tasks()["C2"].reward_function())
    obs, _ = env.reset(seed=TEST_SEED)
    rng, total = np.random.default_rng(TEST_SEED), 0.0
    for _ in range(steps):
        obs, rewards, *_ = env.step(choose(env, obs.astype(np.float32), rng))
        total += rewards.mean()
    return total / steps


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--test-steps", type=int, default=10_000)
    args = parser.parse_args()
    steps = args.test_steps
    kinds = {"p2": "p2", "p3": "p3", "C2 scratch": "C2"}
    seeds = range(args.seeds)
    with ProcessPoolExecutor(2) as pool:
        skills = list(pool.map(train, [(task, seed, args.episodes, args.steps, None)
                                       for task in kinds.values() for seed in seeds]))
        by_kind = {name: skills[i * args.seeds:(i + 1) * args.seeds] for i, name in enumerate(kinds)}
        by_kind["p2 fine-tuned on C2"] = list(pool.map(train, [("C2", seed, args.episodes, args.steps, p2)
                                                               for seed, p2 in zip(seeds, by_kind["p2"])]))

    rows = {"random": [score(lambda env, obs, rng: rng.integers(0, 3, len(obs)), steps)],
            "expert, follows over black": [score(lambda env, obs, rng: expert(env, obs, False), steps)],
            "expert, turns away from black": [score(lambda env, obs, rng: expert(env, obs, True), steps)]}
    labels = {"p2": "p2 alone", "p3": "p3 alone", "C2 scratch": "C2 from scratch",
              "p2 fine-tuned on C2": "p2 fine-tuned on C2"}
    for name, label in labels.items():
        rows[label] = [score(lambda env, obs, rng, f=actor(s): sample_policy(f, obs, rng), steps)
                       for s in by_kind[name]]
    rows["switch: p3 on black, else p2"] = [score(switch(actor(p2), actor(p3)), steps)
                                            for p2, p3 in zip(by_kind["p2"], by_kind["p3"])]
    print(f"C2's reward per step in {TEST_ARENA} ({TRIALS} robots x {steps} steps from seed {TEST_SEED}; "
          f"skills trained {args.episodes} x {args.steps} steps, seeds 0-{args.seeds - 1}):")
    for name, values in rows.items():
        print(f"  {name:32s} {np.mean(values):7.3f}   per seed: {', '.join(f'{v:.3f}' for v in values)}")


if __name__ == "__main__":
    main()
