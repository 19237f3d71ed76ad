"""Throughput benchmarks: every figure is a ratio against a baseline measured in the same run.

These machines are noisy, so absolute steps/s move from run to run; the ratios are what to compare.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from arenas import EPuckEnv, World, load_arena
from arenas.pymunk_reference import build_space
from arenas.robot import BODY_RADIUS, IR_BEARINGS, IR_RANGE

BENCH_ARENA = "Test_Arena_4"


def _timed(fn: Callable[[], None], steps: int) -> float:
    """Seconds per call of ``fn``, best of three rounds of ``steps`` calls."""
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, (time.perf_counter() - start) / steps)
    return best


def _pymunk_floor(steps: int) -> float:
    """Seconds per step of bare pymunk: one ``space.step`` and 8 ``segment_query_first`` (the IR rays)."""
    import pymunk

    space = build_space(load_arena(BENCH_ARENA))
    body = pymunk.Body(0.15, pymunk.moment_for_circle(0.15, 0, BODY_RADIUS))
    body.position = (1.0, 0.8)
    space.add(body, pymunk.Circle(body, BODY_RADIUS))
    query_filter = pymunk.ShapeFilter()
    reach = BODY_RADIUS + IR_RANGE
    angles = [float(b) for b in IR_BEARINGS]

    def floor_step() -> None:
        body.velocity, body.angular_velocity = (0.05, 0.0), 1.0
        space.step(0.064)
        x, y = body.position
        th = body.angle
        for b in angles:
            space.segment_query_first((x, y), (x + reach * math.cos(th + b), y + reach * math.sin(th + b)), 0.0,
                                      query_filter)

    return _timed(floor_step, steps)


def _stepper(world: World, actions: np.ndarray) -> Callable[[], None]:
    """A no-argument step of ``world`` cycling through ``actions``."""
    counter = iter(range(10**12))
    return lambda: world.step(actions[next(counter) % len(actions)])


def bench_env(steps: int = 2000, robots: tuple[int, ...] = (1, 16, 64, 128)) -> dict:
    """Raw pymunk floor vs our single Gymnasium env vs the batched world, all in Test_Arena_4."""
    floor = _pymunk_floor(steps)
    env = EPuckEnv(BENCH_ARENA)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.choice(3, 4096, p=[0.2, 0.6, 0.2]).tolist()
    counter = iter(range(10**12))
    single = _timed(lambda: env.step(actions[next(counter) % 4096]), steps)
    batched = {}
    for n in robots:
        world = World(load_arena(BENCH_ARENA), n)
        world.reset_all(list(range(n)))
        batch_actions = rng.choice(3, (64, n), p=[0.2, 0.6, 0.2])
        per_step = _timed(_stepper(world, batch_actions), max(steps // n, 50))
        batched[n] = n / per_step
    return {
        "arena": BENCH_ARENA,
        "floor_us_per_step": floor * 1e6,
        "single_us_per_step": single * 1e6,
        "single_over_floor": single / floor,
        "batched": batched,
        "batched_over_single": {n: v * single for n, v in batched.items()},
    }


def bench_train(robots: int = 64, steps: int = 100_000, sb3_steps: int = 20_000) -> dict:
    """Our A2C's training steps/s (learning included) vs Stable-Baselines3's A2C on the same env (p1 in its
    scaffold), the same network shape and the same number of robots, in one run on one core."""
    import torch

    from lifelong.agents.a2c import A2C, A2CConfig, Budget
    from lifelong.representation import features_for
    from lifelong.tasks import builtin_tasks

    torch.set_num_threads(1)
    task = builtin_tasks()["p1"]
    config = A2CConfig(robots=robots)
    agent = A2C(task.reward_function(), task.arena(), features_for(1, task.features), config, seed=0)
    start = time.perf_counter()
    result = agent.learn(Budget(1, steps))
    ours = result.steps / (time.perf_counter() - start)
    out = {"robots": robots, "steps_per_s": ours, "sb3_steps_per_s": None, "speedup": None}
    try:
        from stable_baselines3 import A2C as SB3A2C
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        return out
    reward_fn = task.reward_function()
    venv = DummyVecEnv([lambda: EPuckEnv(task.arena(), reward_fn=reward_fn) for _ in range(robots)])
    model = SB3A2C("MlpPolicy", venv, n_steps=config.n_steps, learning_rate=config.learning_rate,
                   ent_coef=config.entropy_coef, gamma=config.gamma, device="cpu", seed=0,
                   policy_kwargs={"net_arch": {"pi": [config.hidden], "vf": [config.hidden]},
                                  "activation_fn": torch.nn.LeakyReLU})
    start = time.perf_counter()
    model.learn(total_timesteps=sb3_steps)
    sb3 = sb3_steps / (time.perf_counter() - start)
    return out | {"sb3_steps_per_s": sb3, "speedup": ours / sb3}
