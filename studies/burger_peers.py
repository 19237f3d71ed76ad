"""Learning the Burger's compounds from scratch: our PPO against Stable-Baselines3's PPO and SAC, each trained
in increments of the stream's size and checked after every increment, to find the steps each needs to reach the
stream's target.

Every learner trains on the task's reward in the task's training arena (Burger_Test_Arena for a compound)
through the same environment class (``lifelong.arenas.RobotEnv``; SB3 sees it as a Gymnasium env), observing
all 38 features, with two hidden layers of 64 LeakyReLU units. Our PPO and SB3's PPO share every setting (32
robots or envs, 64 steps each per rollout, minibatches of 64, 10 epochs, lr 3e-4, clip 0.2, GAE 0.95, gamma
0.9); SAC keeps SB3's defaults (one env, a gradient step per step, batch 256) with gamma 0.9 and the same net.
After each increment the policy is checked exactly as the stream's solve checks a skill: its deterministic
action (our and SB3 PPO's Gaussian mean, SAC's squashed mean) on the stream's check seeds (3 trials x 2 x
1,000 steps from seed 30,000 at the quick scale; with ``--stream-json``, the check that stream recorded: 5 x 2 x
2,000 at the paper scale) in the task's test arena. The target of each task is the one
the stream used, read from its JSON (``lifelong experiment stream --robot turtlebot3-burger --json``). The
curves' steps are what each learner trained: both train whole rollouts of 2,048 steps, so an increment of
5,000 trains 4,096 of ours and, carried over, about 5,000 of SB3's.

Backs: docs/results.md, "The second robot", the peers table.

With ``--full-budget`` each learner trains to the cap whatever its checks say, and is then tested on 10 trials
x 2 x 1,000 steps from the test seeds (50,000 on): our scratch against SB3's at the same budget.

Run: python studies/burger_peers.py --stream-json out/stream_burger.json --tasks B1 B4 --learners ours sb3-ppo
     --increment 5000 --cap 100000
     python studies/burger_peers.py --targets B1=172 --tasks B1 --learners sb3-sac --cap 100000
     python studies/burger_peers.py --tasks B1 B4 --learners ours sb3-ppo --increment 100000 --cap 1000000
     --full-budget --seeds 2 [--first-seed 2]
     (learners ``ours-orthogonal``, ``ours-joint-clip``, ``ours-as-sb3``: our PPO with SB3's choices, OURS)
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from typing import NamedTuple

import numpy as np
import torch
from lifelong.arenas import RobotEnv
from lifelong.arenas.robot_world import make_world

from lifelong import PPO, Budget, PPOConfig, builtin_tasks
from lifelong.agents.networks import numpy_actor
from lifelong.agents.spec import LOG_STD
from lifelong.representation import FULL, features_for

ROBOT = "turtlebot3-burger"
OURS = {"ours": {}, "ours-orthogonal": {"weight_init": "orthogonal"}, "ours-joint-clip": {"grad_clip": "joint"},
        "ours-as-sb3": {"weight_init": "orthogonal", "grad_clip": "joint"}}
"""Our PPO as shipped, and with Stable-Baselines3's choices where they differ: its orthogonal first networks
(``PPOConfig.weight_init``), its gradient clipping of both networks together (``grad_clip``), or both."""
CHECK_SEED, TRIALS, EPISODES, STEPS = 30_000, 3, 2, 1_000
TEST_SEED, TEST_TRIALS = 50_000, 10
"""The full-budget test: the experiments' test seeds, more trials than a check."""


class Shape(NamedTuple):
    """How a check runs: ``trials`` x ``episodes`` x ``steps`` from start seeds ``seed`` + i, the policy acting by
    its mean or, with ``drawn``, drawing its actions (``--actions drawn``). A stream's JSON says its own
    (``check``: 5 x 2 x 2,000 at the paper scale), and its targets are rewards per such episode."""

    trials: int
    episodes: int
    steps: int
    seed: int
    drawn: bool = False


def check(act, task, features, trials: int = TRIALS, seed: int = CHECK_SEED, shape: Shape | None = None) -> float:
    """Mean reward per check episode of the policy ``act`` (a batch of observations of ``features``, in that
    order -> actions); ``shape`` (default: the quick scale's check) overrides ``trials`` and ``seed``."""
    shape = shape or Shape(trials, EPISODES, STEPS, seed)
    arena = task.resolve_arena(None)
    world = make_world(arena, shape.trials)
    columns = [world.features.index(f) for f in features]
    readings = world.reset_all([shape.seed + i for i in range(shape.trials)])
    reward = task.reward_function()
    if hasattr(reward, "reset"):
        reward.reset(np.ones(shape.trials, dtype=bool))
    total = np.zeros(shape.trials)
    for _ in range(shape.episodes * shape.steps):
        readings = world.step(act(readings.state[:, columns]))
        total += reward(readings)
    return float(total.mean() / shape.episodes)


def _test(act, task, features) -> float:
    return check(act, task, features, TEST_TRIALS, TEST_SEED)


def ours(task, seed: int, increment: int, cap: int, target: float, stop: bool = True,
         changes: dict | None = None, shape: Shape | None = None) -> dict:
    torch.set_num_threads(1)
    features = features_for(FULL, task.features, ROBOT)
    config = PPOConfig(hidden=(64, 64), **(changes or {}))
    agent = PPO(task.reward_function(), task.arena(), features, config, seed=seed)
    curve, spent = [], 0
    for _ in range(increment, cap + 1, increment):
        result = agent.learn(Budget(1, increment))
        spent += result.steps  # whole rollouts of 2,048: 4,096 for an increment of 5,000
        forward = numpy_actor(result.architecture, result.actor)
        std = np.exp(result.actor[LOG_STD].numpy()) if shape is not None and shape.drawn else None
        noise = np.random.default_rng(seed)

        def act(x, f=forward, std=std, noise=noise):
            mean = f(x.astype(np.float32))
            return mean if std is None else mean + std * noise.standard_normal(mean.shape)

        curve.append((spent, check(act, task, features, shape=shape)))
        if stop and curve[-1][1] >= target:
            break
    return {"curve": curve} | ({} if stop else {"test": _test(act, task, features)})


def sb3(kind: str, task, seed: int, increment: int, cap: int, target: float, stop: bool = True,
        shape: Shape | None = None) -> dict:
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    net = {"activation_fn": torch.nn.LeakyReLU}
    observed = RobotEnv(task.arena()).features  # what SB3 sees: the env's observation, in its order
    if kind == "sb3-ppo":
        c = PPOConfig(hidden=(64, 64))
        venv = DummyVecEnv([lambda: RobotEnv(task.arena(), reward_fn=task.reward_function())
                            for _ in range(c.robots)])
        model = SB3PPO("MlpPolicy", venv, n_steps=c.n_steps, batch_size=c.batch_size, n_epochs=c.n_epochs,
                       learning_rate=c.learning_rate, clip_range=c.clip_range, gae_lambda=c.gae_lambda,
                       gamma=c.gamma, ent_coef=c.entropy_coef, device="cpu", seed=seed,
                       policy_kwargs=net | {"net_arch": {"pi": [64, 64], "vf": [64, 64]}})
    else:
        env = RobotEnv(task.arena(), reward_fn=task.reward_function())
        model = SAC("MlpPolicy", env, gamma=0.9, device="cpu", seed=seed, policy_kwargs=net | {"net_arch": [64, 64]})
    model.set_logger(Logger(None, []))
    drawn = shape is not None and shape.drawn  # the stream's checks drew their actions (--actions drawn)
    curve = []
    for _ in range(increment, cap + 1, increment):
        model.learn(total_timesteps=increment, reset_num_timesteps=False)
        spent = model.num_timesteps  # SB3 too trains whole rollouts, and carries the overshoot to the next call
        curve.append((spent, check(lambda x: model.predict(x, deterministic=not drawn)[0], task, observed,
                                   shape=shape)))
        if stop and curve[-1][1] >= target:
            break
    test = {} if stop else {"test": _test(lambda x: model.predict(x, deterministic=True)[0], task, observed)}
    return {"curve": curve} | test


def run(job: tuple) -> dict:
    """One learner on one task: ``(learner, task, seed, increment, cap, target[, stop[, shape]])``; without
    ``stop`` it trains to the cap and is tested there; ``shape``: the stream's check (default the quick one)."""
    who, name, seed, increment, cap, target, *rest = job
    stop = rest[0] if rest else True
    shape = rest[1] if len(rest) > 1 else None
    task = builtin_tasks(ROBOT)[name]
    start = time.perf_counter()
    out = (ours(task, seed, increment, cap, target, stop, OURS[who], shape) if who in OURS
           else sb3(who, task, seed, increment, cap, target, stop, shape))
    reached = next((steps for steps, reward in out["curve"] if reward >= target), None)
    return {"learner": who, "task": name, "seed": seed, "target": target, "reached_at": reached,
            "best": max(r for _, r in out["curve"]), "curve": out["curve"], "test": out.get("test"),
            "wall_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stream-json", help="the stream experiment's --json output, for its targets")
    parser.add_argument("--targets", nargs="+", default=[], metavar="TASK=REWARD",
                        help="targets by hand (an earlier stream's), beside or instead of --stream-json")
    parser.add_argument("--tasks", nargs="+", default=["B1", "B2", "B3", "B4", "B5", "B6", "B7"])
    parser.add_argument("--learners", nargs="+", default=["ours", "sb3-ppo", "sb3-sac"],
                        choices=[*OURS, "sb3-ppo", "sb3-sac"])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0, help="seeds FIRST .. FIRST + SEEDS - 1")
    parser.add_argument("--increment", type=int, default=5_000)
    parser.add_argument("--cap", type=int, default=100_000)
    parser.add_argument("--sac-cap", type=int, default=None, help="a lower cap for SAC, which is slow on CPU")
    parser.add_argument("--full-budget", action="store_true",
                        help="train every learner to the cap and test it there, instead of stopping at the target")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="out/burger_peers.json")
    args = parser.parse_args()
    targets, shape = {}, None
    if args.stream_json:
        streamed = json.loads(open(args.stream_json).read())
        targets = {row["task"]: row["target"] for row in streamed["rows"]}
        c = streamed.get("check")  # the stream's own check, in whose episodes its targets are rewards
        shape = None if c is None else Shape(c["trials"], c["episodes"], c["steps"], c["seed"],
                                             not c.get("deterministic", True))
    targets |= {name: float(value) for name, _, value in (given.partition("=") for given in args.targets)}
    missing = [t for t in args.tasks if t not in targets]
    if missing and not args.full_budget:
        parser.error(f"no target for {', '.join(missing)}: give --stream-json or --targets TASK=REWARD")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    jobs = [(who, t, seed, args.increment, args.sac_cap if who == "sb3-sac" and args.sac_cap else args.cap,
             targets.get(t, float("inf")), not args.full_budget, shape)
            for t in args.tasks for who in args.learners for seed in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run, jobs))
    for r in rows:
        print(f"{r['task']} {r['learner']:8s} seed {r['seed']}: target {r['target']:.1f}, reached at "
              f"{r['reached_at'] if r['reached_at'] else 'not within the cap'}, best {r['best']:.1f}, "
              f"{r['wall_s']:.0f} s" + (f", test at the cap {r['test']:.1f}" if r["test"] is not None else ""))
    from pathlib import Path

    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(rows))


if __name__ == "__main__":
    main()
