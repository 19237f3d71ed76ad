"""Why C2 (follow the blue robot AND avoid black) is not really compound in Test_Arena_4: a measurement.

The blue robot drives over black floor as if it were not there. A follower that keeps off black loses it, and
with one camera bit it takes long to find it again; a follower that goes along pays for the black floor. This
script scores, on C2's reward in Test_Arena_4 and on the same seeds:

- p2 alone and p3 alone (skills trained in their scaffolds), and a random policy;
- "switch": p3's skill while a ground sensor sees black, p2's otherwise (the behaviour C2 asks for);
- two privileged followers that read the blue robot's true bearing (studies/p2_expert.py): one drives after
  it over black; the other also reads the floor map and never drives into black: where the way ahead is black
  it turns towards the blue robot in place (watching it across the black region), and on black it drives out.
  Neither avoids obstacles; what matters is their difference;
- C2 learned from scratch in Test_Arena_2 (its training arena), and p2's skill fine-tuned on C2 there.

Besides the reward it prints where each behaviour's reward goes: the share of steps the blue robot is out of
sight, the mean share of ground sensors on black, and the mean forward progress (p2 and p3 both pay for it).

Backs: docs/results.md, "C2, the documented exception": p2 alone dominates C2 on these arenas, and
every behaviour that keeps off black loses the blue robot.

Run: python studies/c2_tradeoff.py [--episodes 50] [--steps 20000] [--seeds 2] [--test-steps 10000]
                                    [--arena Test_Arena_4 --arena Test_Arena_2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from lifelong.arenas import EPuckVectorEnv

from lifelong import A2C, Budget, builtin_tasks
from lifelong.agents.networks import NumpyForward, numpy_actor, sample_policy
from lifelong.experiments import SCALES
from lifelong.representation import FULL, features_for
from lifelong.rewards import black_failure, lost_failure, progress

TRIALS, TEST_SEED = 10, 20_000
LOOK_AHEAD = 0.05
"""m: how far ahead of its centre the edge-waiting follower checks the floor (ground sensors sit at 3 cm)."""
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
    return numpy_actor(skill["architecture"], skill["actor"])


def bearing_to_blue(env: EPuckVectorEnv) -> np.ndarray:
    """Each robot's true bearing to the blue robot, radians in [-pi, pi) (privileged)."""
    world = env.world
    to_blue = world.blue[:, 0] - world.poses[:, :2]
    return (np.arctan2(to_blue[:, 1], to_blue[:, 0]) - world.poses[:, 2] + np.pi) % (2 * np.pi) - np.pi


def expert(env: EPuckVectorEnv, obs: np.ndarray) -> np.ndarray:
    """Turn towards the blue robot's true bearing, drive when facing it, over black or not."""
    bearing = bearing_to_blue(env)
    return np.where(np.abs(bearing) < 0.15, 1, np.where(bearing > 0, 0, 2))


def edge_waiting_expert(env: EPuckVectorEnv, obs: np.ndarray) -> np.ndarray:
    """:func:`expert`, but never driving into black (read off the floor map): it turns towards the blue robot
    in place where the way ahead is black, and drives out of black, or turns to its white side, when on it."""
    poses, towards = env.world.poses, expert(env, obs)
    x, y, heading = poses[:, 0], poses[:, 1], poses[:, 2]
    ahead_x, ahead_y = x + LOOK_AHEAD * np.cos(heading), y + LOOK_AHEAD * np.sin(heading)
    black_ahead = np.zeros(len(obs), dtype=bool)
    for region in env.world.spec.black_regions:
        black_ahead |= region.distance(ahead_x, ahead_y) == 0
    watch = np.where(bearing_to_blue(env) > 0, 0, 2)
    off_black = np.where((towards == 1) & black_ahead, watch, towards)
    leave = np.where(~black_ahead, 1, np.where(obs[:, 8] > obs[:, 10], 2, 0))
    return np.where(obs[:, 8:11].any(axis=1), leave, off_black)


def switch(follow: NumpyForward, avoid: NumpyForward):
    """The avoid skill's action while a ground sensor sees black, the follow skill's otherwise."""
    def choose(env: EPuckVectorEnv, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        on_black = obs[:, 8:11].any(axis=1)
        return np.where(on_black, sample_policy(avoid, obs, rng), sample_policy(follow, obs, rng))
    return choose


def score(choose, arena: str, steps: int) -> np.ndarray:
    """C2's reward per step in ``arena``, TRIALS robots from the same seeds, and where it went: the share of
    steps out of sight of the blue robot, the mean share of ground sensors on black, the mean progress."""
    c2 = builtin_tasks()["C2"].reward_function()
    totals = np.zeros(4)

    def reward(readings) -> np.ndarray:
        totals[1:] += lost_failure(readings).mean(), black_failure(readings).mean(), progress(readings).mean()
        return c2(readings)

    env = EPuckVectorEnv(TRIALS, arena, reward_fn=reward)
    obs, _ = env.reset(seed=TEST_SEED)
    rng = np.random.default_rng(TEST_SEED)
    for _ in range(steps):
        obs, rewards, *_ = env.step(choose(env, obs.astype(np.float32), rng))
        totals[0] += rewards.mean()
    return totals / steps


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--test-steps", type=int, default=10_000)
    parser.add_argument("--arena", action="append", help="where to score the behaviours (repeatable; default "
                        "Test_Arena_4, where Table III tests every compound)")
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

    for arena in args.arena or ["Test_Arena_4"]:
        print_scores(arena, steps, by_kind, f"skills trained {args.episodes} x {args.steps} steps, "
                                            f"seeds 0-{args.seeds - 1}")


def print_scores(arena: str, steps: int, by_kind: dict[str, list[dict]], trained: str) -> None:
    """Score every behaviour in ``arena`` and print one row each."""
    rows = {"random": [score(lambda env, obs, rng: rng.integers(0, 3, len(obs)), arena, steps)],
            "expert, follows over black": [score(lambda env, obs, rng: expert(env, obs), arena, steps)],
            "expert, waits at black's edge": [score(lambda env, obs, rng: edge_waiting_expert(env, obs), arena,
                                                     steps)]}
    labels = {"p2": "p2 alone", "p3": "p3 alone", "C2 scratch": "C2 from scratch",
              "p2 fine-tuned on C2": "p2 fine-tuned on C2"}
    for name, label in labels.items():
        rows[label] = [score(lambda env, obs, rng, f=actor(s): sample_policy(f, obs, rng), arena, steps)
                       for s in by_kind[name]]
    rows["switch: p3 on black, else p2"] = [score(switch(actor(p2), actor(p3)), arena, steps)
                                            for p2, p3 in zip(by_kind["p2"], by_kind["p3"])]
    print(f"C2's reward per step in {arena} ({TRIALS} robots x {steps} steps from seed {TEST_SEED}; {trained}):")
    print(f"  {'':32s} {'reward':>7s}   {'lost':>5s} {'black':>5s} {'progress':>8s}   reward per seed")
    for name, values in rows.items():
        reward, lost, black, forward = np.mean(values, axis=0)
        print(f"  {name:32s} {reward:7.3f}   {lost:5.2f} {black:5.2f} {forward:8.2f}   "
              f"{', '.join(f'{v[0]:.3f}' for v in values)}")


if __name__ == "__main__":
    main()
