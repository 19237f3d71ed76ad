"""Throughput benchmarks: every figure is a ratio against a baseline measured in the same run.

These machines are noisy, so absolute steps/s move from run to run; the ratios are what to compare.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from lifelong.arenas import EPuckEnv, World, load_arena
from lifelong.arenas.epuck_body import BODY_RADIUS, IR_BEARINGS, IR_RANGE
from lifelong.arenas.pymunk_reference import build_space
from lifelong.arenas.robot_files import EPUCK, load_robot
from lifelong.arenas.robot_world import make_world
from lifelong.errors import InputError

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


def _actions(world: World, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Random actions that mostly drive forward: the e-puck's 60 % forward, a continuous robot's (v, w) drawn
    around half speed ahead."""
    if world.robot.continuous:
        return np.clip(rng.normal([0.5, 0.0], [0.4, 0.5], (*shape, 2)), -1, 1)
    return rng.choice(3, shape, p=[0.2, 0.6, 0.2])


def _env_speed(arena, steps: int, robots: tuple[int, ...]) -> tuple[float, dict[int, float]]:
    """Seconds per step of a single env, and robot-steps/s of the batched world at each size, in ``arena``."""
    env = EPuckEnv(arena)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = list(_actions(env.world, rng, (4096,)))
    counter = iter(range(10**12))
    single = _timed(lambda: env.step(actions[next(counter) % 4096]), steps)
    batched = {}
    for n in robots:
        world = make_world(env.spec_arena, n)
        world.reset_all(list(range(n)))
        batch_actions = _actions(world, rng, (64, n))
        per_step = _timed(_stepper(world, batch_actions), max(steps // n, 50))
        batched[n] = n / per_step
    return single, batched


def robot_arena(robot: str) -> str:
    """The arena ``bench env --robot`` times: the robot's test arena (its profile's)."""
    from lifelong.profiles import profile

    arena = profile(robot).test_arena
    if arena is None:
        raise InputError(f"the {robot}'s profile names no test arena for bench env to time: give --arena")
    return arena


def _bench_primitive(robot: str | None):
    """The task ``bench train`` trains: the first primitive of the robot's experiment suite (p1, b1)."""
    from lifelong.experiments.runner import suite
    from lifelong.tasks import builtin_tasks

    return builtin_tasks(robot)[suite(robot or EPUCK).primitives[0]]


def bench_env(steps: int = 2000, robots: tuple[int, ...] = (1, 16, 64, 128), arena: str | Path | None = None) -> dict:
    """Raw pymunk floor vs our single Gymnasium env vs the batched world, all in Test_Arena_4; with ``arena``,
    the same single and batched figures there too, as ratios to Test_Arena_4's in the same run."""
    floor = _pymunk_floor(steps)
    single, batched = _env_speed(BENCH_ARENA, steps, robots)
    result = {
        "arena": BENCH_ARENA,
        "floor_us_per_step": floor * 1e6,
        "single_us_per_step": single * 1e6,
        "single_over_floor": single / floor,
        "batched": batched,
        "batched_over_single": {n: v * single for n, v in batched.items()},
    }
    if arena is not None:
        spec = load_arena(arena)
        other_single, other_batched = _env_speed(spec, steps, robots)
        result["other"] = {"arena": spec.name, "robot": spec.robot_name, "blue_robots": len(spec.blue_robots),
                           "lights": len(spec.lights or ()),
                           "single_us_per_step": other_single * 1e6, "single_over_default": other_single / single,
                           "batched": other_batched,
                           "batched_over_default": {n: other_batched[n] / batched[n] for n in robots}}
    return result


def bench_train(robots: int = 64, steps: int = 100_000, sb3_steps: int = 20_000, log_overhead: bool = False,
                learner: str = "a2c", robot: str | None = None) -> dict:
    """Our learner's training steps/s (learning included) vs Stable-Baselines3's same algorithm on the same env
    (p1 in its scaffold; for ``robot="turtlebot3-burger"`` b1 in its scaffold, with that robot's default
    network), the same network, robots and batch, in one run on one core: A2C (n_steps 8) or PPO (n_steps 64 a
    robot, minibatches of 64, 10 epochs, Adam).

    With ``log_overhead``, also the same steps in episodes of 5,000 with and without training logs (CSV, and
    TensorBoard if installed), five rounds alternating; the overhead is the median of the rounds' ratios: what
    ``lifelong train --log-dir`` costs."""
    import torch

    from lifelong.agents.config import Budget
    from lifelong.agents.learners import learner_for, robot_defaults
    from lifelong.agents.networks import hidden_layers
    from lifelong.representation import features_for

    torch.set_num_threads(1)
    task, config = _bench_primitive(robot), robot_defaults(robot, learner, robots=robots)
    A2C = learner_for(config)  # noqa: N806  (the class of the learner measured)

    def rate(budget: Budget, logger=None) -> float:
        agent = A2C(task.reward_function(), task.arena(), features_for(1, task.features, task.robot), config, seed=0)
        start = time.perf_counter()
        result = agent.learn(budget, logger=logger)
        if logger is not None:
            logger.close()  # it writes what is still buffered: part of the cost
        return result.steps / (time.perf_counter() - start)

    ours = rate(Budget(1, steps))
    out = {"robots": robots, "robot": task.robot, "task": task.name, "hidden": list(hidden_layers(config.hidden)),
           "steps_per_s": ours, "sb3_steps_per_s": None, "speedup": None}
    if log_overhead:
        import tempfile

        from lifelong.agents.logger import run_logger

        # episodes of the quick budget's 5,000 steps (TensorBoard writes once an episode); the first run above
        # warmed up, and the rounds alternate so that drift hits both alike
        episodes = Budget(max(1, steps // 5000), min(steps, 5000))
        plain, logged = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(5):
                plain.append(rate(episodes))
                logged.append(rate(episodes, run_logger(Path(tmp) / str(i))))
        ratios = sorted(b / a for a, b in zip(plain, logged))  # each pair ran back to back
        out |= {"logged_steps_per_s": float(np.median(logged)), "log_overhead": 1 - float(np.median(ratios))}
    sb3 = _sb3_in_a_process(robots, sb3_steps, learner, robot)
    return out if sb3 is None else out | {"sb3_steps_per_s": sb3, "speedup": ours / sb3}


def _sb3_in_a_process(robots: int, sb3_steps: int, learner: str, robot: str | None) -> float | None:
    """:func:`sb3_rate` in a fresh process with torch's own kernels for this CPU: ``import lifelong`` pins
    torch to its portable ones (:data:`lifelong.PORTABLE_KERNELS`), which would slow Stable-Baselines3 down and
    flatter the ratio. None: Stable-Baselines3 is not installed."""
    import subprocess
    import sys

    import lifelong

    env = os.environ | {name: "" for name in lifelong.PORTABLE_KERNELS_SET}
    call = f"sb3_rate({robots}, {sb3_steps}, {learner!r}, {robot!r})"
    code = f"import json; from lifelong.tools.bench import sb3_rate; print(json.dumps({call}))"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the Stable-Baselines3 measurement failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def sb3_rate(robots: int, sb3_steps: int, learner: str = "a2c", robot: str | None = None) -> float | None:
    """Stable-Baselines3's training steps/s with the algorithm, network, robots and batch of
    :func:`bench_train`; None when it is not installed."""
    import torch

    from lifelong.agents.learners import robot_defaults
    from lifelong.agents.networks import hidden_layers

    torch.set_num_threads(1)
    try:
        from stable_baselines3 import A2C as SB3A2C
        from stable_baselines3 import PPO as SB3PPO
        from stable_baselines3.common.logger import Logger
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        return None
    task, config = _bench_primitive(robot), robot_defaults(robot, learner, robots=robots)
    reward_fn = task.reward_function()
    venv = DummyVecEnv([lambda: EPuckEnv(task.arena(), reward_fn=reward_fn) for _ in range(robots)])
    layers = list(hidden_layers(config.hidden))
    common = {"n_steps": config.n_steps, "learning_rate": config.learning_rate, "ent_coef": config.entropy_coef,
              "gamma": config.gamma, "device": "cpu", "seed": 0,
              "policy_kwargs": {"net_arch": {"pi": layers, "vf": layers}, "activation_fn": torch.nn.LeakyReLU}}
    if config.learner == "ppo":
        model = SB3PPO("MlpPolicy", venv, batch_size=config.batch_size, n_epochs=config.n_epochs,
                       clip_range=config.clip_range, gae_lambda=config.gae_lambda, **common)
    else:
        model = SB3A2C("MlpPolicy", venv, **common)
    model.set_logger(Logger(None, []))  # SB3's default logger leaves an empty SB3-<date> folder in /tmp per run
    start = time.perf_counter()
    model.learn(total_timesteps=sb3_steps)
    # the steps it trained: whole rollouts (20,480 for 20,000 asked), as ours are counted
    return model.num_timesteps / (time.perf_counter() - start)


def bench_eval(groups: int = 11, trials: int = 10, steps: int = 2000, robot: str | None = None) -> dict:
    """The experiments' test phase: ``groups`` policies x ``trials`` robots on C4's reward in Test_Arena_4
    (for ``robot="turtlebot3-burger"``, B4's in Burger_Test_Arena, Gaussian skills of that robot's default
    network), each group in its own world vs all of them in one batched world (what ``lifelong experiment``
    does)."""
    from lifelong.agents.learners import robot_defaults
    from lifelong.agents.networks import architecture, initial_networks, robot_head
    from lifelong.arenas import FEATURES
    from lifelong.experiments.runner import suite
    from lifelong.measure.trials import Policy, evaluate_trials
    from lifelong.tasks import builtin_tasks

    task = builtin_tasks(robot)[suite(robot or EPUCK).compounds[-1]]  # C4's pattern: every primitive of the suite
    if load_robot(robot).epuck_world:
        arena, features, hidden = load_arena(BENCH_ARENA), FEATURES, 32
    else:
        hidden = robot_defaults(robot).hidden
        arena = task.arena()
        features = make_world(arena, 1).features
    policies = []
    for seed in range(groups):
        actor, _ = initial_networks(features, hidden, seed, head=robot_head(robot))
        policies.append(Policy(actor.state_dict(), architecture(actor), tuple(features), robot))
    reward, seeds = task.reward_function(), list(range(trials))
    evaluate_trials(policies[:1] * trials, reward, arena, 1, 50)  # compile the kernels outside the timing
    start = time.perf_counter()
    for p in policies:
        evaluate_trials([p] * trials, reward, arena, 1, steps, seeds=seeds)
    separate = time.perf_counter() - start
    start = time.perf_counter()
    evaluate_trials([p for p in policies for _ in seeds], reward, arena, 1, steps, seeds=seeds * groups)
    together = time.perf_counter() - start
    return {"robot": robot or EPUCK, "arena": arena.name, "groups": groups, "trials": trials, "steps": steps,
            "separate_s": separate, "together_s": together, "speedup": separate / together,
            "robot_steps_per_s": groups * trials * steps / together}


def bench_db(skills: int = 1000, url: str | None = None) -> dict:
    """Knowledge-base speed through the library's store: storing a skill (weights, run and lineage in one
    transaction) with an evaluation (a second one), and the report over ``skills`` skills, from a fresh
    library. On a temporary SQLite file, or on ``url``, which must name an empty database it may fill."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return _bench_db(url or str(Path(tmp) / "bench.db"), skills)


def _bench_db(db: str, skills: int) -> dict:
    import tempfile

    from lifelong.agents.config import A2CConfig, Budget, TrainResult
    from lifelong.agents.networks import architecture, initial_networks
    from lifelong.library import Library
    from lifelong.rooms.scheduler import TrainJob

    lib = Library(db)
    if lib.tasks():
        raise InputError(f"bench db fills the database it is given: {db} is not empty; give it an empty one")
    lib.add_builtin_tasks()
    tasks = [lib.task(t.name) for t in lib.tasks()]
    actor, critic = initial_networks(tuple(tasks[-1].features), 32, 0)
    result = TrainResult(actor.state_dict(), critic.state_dict(), architecture(actor),
                         [float(e) for e in range(50)], 1_000_000, 10.0)
    start = time.perf_counter()
    for i in range(skills):
        job = TrainJob(tasks[i % len(tasks)], 1, Budget(50, 20_000), seed=i, config=A2CConfig())
        skill = lib.store.add_trained(job, result, "trained", [(i, "constituent")] if i > 0 and i % 3 == 0 else [])
        lib.store_evaluation(skill, job.task.name, "Test_Arena_4", [[1.0] * 5] * 10, list(range(10)), 2000)
    store = (time.perf_counter() - start) / skills
    start = time.perf_counter()
    fresh = Library(db)  # as `lifelong report` does
    report = fresh.report()
    query = time.perf_counter() - start
    fresh.close()
    html = {}
    with tempfile.TemporaryDirectory() as tmp:
        from lifelong.tools.site import write_site

        for trajectories in (False, True):  # as `lifelong report --html` does, from a fresh library each time
            start = time.perf_counter()
            with Library(db) as site_lib:
                write_site(site_lib, Path(tmp) / "site", trajectories)
            html["html_with_trajectories_s" if trajectories else "html_s"] = time.perf_counter() - start
    lib.close()
    return {"skills": skills, "backend": lib.store.engine.url.get_backend_name(), "store_ms_per_skill": store * 1e3,
            "report_s": query, "report_tasks": len(report), "report_skills": sum(len(t.skills) for t in report),
            **html}


def bench_update(batch: int = 512, steps: int = 300) -> list[dict]:
    """The learner's gradient step, hand-written (``lifelong.agents.update``) against torch autograd with
    ``clip_grad_norm_`` and ``torch.optim`` (``reference_a2c_loss``), on the same batches, for the paper's
    12-32-3 network, a 64-64 one and a Gaussian head of 2 actions: samples per second of each, one core."""
    import copy

    import torch

    from lifelong.agents.networks import initial_networks
    from lifelong.agents.spec import categorical, gaussian
    from lifelong.agents.update import FlatParameters, Optimizer
    from lifelong.arenas.features import PAPER_FEATURES

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    out = []
    for name, hidden, head in (("12-32-3", 32, categorical(3)), ("12-64-64-3", (64, 64), categorical(3)),
                               ("12-64-64, Gaussian of 2", (64, 64), gaussian(2, [-1, -1], [1, 1]))):
        actor, critic = initial_networks(PAPER_FEATURES, hidden, 0, head)
        ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
        params = FlatParameters(actor, critic)
        ours = Optimizer("adam", params, 1e-3, 0.5)
        theirs = torch.optim.Adam([*ref_actor.parameters(), *ref_critic.parameters()], lr=1e-3)
        # a pool of batches, cycled: one batch repeated drives a softmax policy to logit spreads of a thousand,
        # whose float32 gradients are denormal (microcode-slow on Intel CPUs), which no training run sees
        pool = [_update_batch(rng, batch, head.kind) for _ in range(BATCH_POOL)]
        tensors = [tuple(torch.from_numpy(a) for a in b) for b in pool]
        hand = [partial(_hand_written_step, params, ours, *b) for b in pool]
        autograd = [partial(_autograd_step, ref_actor, ref_critic, theirs, *b) for b in tensors]
        rates = {}
        for label, step in (("hand_written", hand), ("autograd", autograd)):
            for i in range(20):
                step[i % BATCH_POOL]()
            start = time.perf_counter()
            for i in range(steps):
                step[i % BATCH_POOL]()
            rates[label] = batch * steps / (time.perf_counter() - start)
        out.append({"network": name, "batch": batch, "hand_written_samples_per_s": rates["hand_written"],
                    "autograd_samples_per_s": rates["autograd"], "speedup": rates["hand_written"] / rates["autograd"]})
    return out


BATCH_POOL = 16


def _update_batch(rng: np.random.Generator, batch: int, head: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random binary states, actions and returns: one batch of :func:`bench_update`."""
    from lifelong.arenas.features import PAPER_FEATURES

    x = (rng.random((batch, len(PAPER_FEATURES))) > 0.5).astype(np.float32)
    actions = rng.standard_normal((batch, 2)).astype(np.float32) if head == "gaussian" else rng.integers(0, 3, batch)
    return x, actions, rng.standard_normal(batch).astype(np.float32)


def _hand_written_step(params, optimizer, x, actions, returns) -> None:
    from lifelong.agents.update import a2c_gradients

    a2c_gradients(params, x, actions, returns, 0.03, 0.5)
    optimizer.step()


def _autograd_step(actor, critic, optimizer, x, actions, returns) -> None:
    from torch import nn

    from lifelong.agents.update import reference_a2c_loss

    total, _ = reference_a2c_loss(actor, critic, x, actions, returns, 0.03, 0.5)
    optimizer.zero_grad()
    total.backward()
    nn.utils.clip_grad_norm_(actor.parameters(), 0.5)
    nn.utils.clip_grad_norm_(critic.parameters(), 0.5)
    optimizer.step()
