"""Peers on a stream's tasks: Stable-Baselines3's A2C and PPO learn each task from scratch, in the stream's
increments, checked after each as the stream's solve checks, stopping at the stream's target. Any robot: the
stream's JSON says which, its targets, its check, its increment and its cap.

Every peer trains on the task's reward in the task's training arena through ``lifelong.arenas.RobotEnv`` (it
observes every feature that arena lets the robot read), with the robot's default learner's settings (its
robots as SB3's envs, rollout length, learning rate, entropy bonus, gamma, hidden layers with LeakyReLU). After
each increment its deterministic action is checked on the stream's check seeds in the task's test arena
(``burger_peers.check``). The steps are what SB3 trained: whole rollouts, the overshoot carried over.

The summary compares, over the tasks run: the stream's library arm, its scratch arm (ours, stopping at the same
target), each peer, the best single learner, and an oracle that takes the fastest learner for each task. A
peer that does not reach a target within the cap is counted at the cap and said so.

Backs: docs/results.md, "Long streams of drawn compounds", the peers.

Run: python studies/stream_peers.py --stream-json out/paper_long_min_quick.json --compounds --seeds 3
     --learners sb3-a2c sb3-ppo [--tasks NAME ...] [--workers 2] [--out out/stream_peers.json]
     python studies/stream_peers.py --stream-json docs/results/stream-paper-long-min-quick.json --compounds
     --runs out/stream_peers.json   (the same peers against another run of the stream: trains nothing)
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from burger_peers import Shape, check
from lifelong.arenas import RobotEnv

from lifelong import Library
from lifelong.agents.learners import robot_defaults
from lifelong.agents.networks import hidden_layers
from lifelong.experiments.stream import read_stream


def _specs(stream: dict) -> dict:
    """The stream's tasks by name, read again from its file (a drawn stream's compounds are made there)."""
    with tempfile.TemporaryDirectory() as scratch:
        with Library(str(Path(scratch) / "kb.db")) as lib:
            return {t.name: t for t in read_stream(stream["path"], lib).tasks}


def peer(job: tuple) -> dict:
    """One SB3 learner on one task: ``(learner, stream_json_path, task, seed)``."""
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    learner, path, name, seed = job
    stream = json.loads(Path(path).read_text())
    task = _specs(stream)[name]
    row = next(r for r in stream["rows"] if r["task"] == name)
    c, limits = stream["check"], stream["limits"]
    shape = Shape(c["trials"], c["episodes"], c["steps"], c["seed"], not c.get("deterministic", True))
    torch.set_num_threads(1)
    config = robot_defaults(stream["robot"], learner.removeprefix("sb3-"))
    reward = task.reward_function()
    venv = DummyVecEnv([lambda: RobotEnv(task.arena(), reward_fn=reward) for _ in range(config.robots)])
    layers = list(hidden_layers(config.hidden))
    common = {"n_steps": config.n_steps, "learning_rate": config.learning_rate, "ent_coef": config.entropy_coef,
              "gamma": config.gamma, "device": "cpu", "seed": seed,
              "policy_kwargs": {"net_arch": {"pi": layers, "vf": layers}, "activation_fn": torch.nn.LeakyReLU}}
    if learner == "sb3-ppo":
        model = PPO("MlpPolicy", venv, batch_size=config.batch_size, n_epochs=config.n_epochs,
                    clip_range=config.clip_range, gae_lambda=config.gae_lambda, **common)
    else:
        model = A2C("MlpPolicy", venv, **common)
    model.set_logger(Logger(None, []))
    observed = RobotEnv(task.arena()).features

    def act(x):
        return model.predict(x, deterministic=not shape.drawn)[0]

    start, curve = time.perf_counter(), []
    for _ in range(limits["increment"], limits["cap"] + 1, limits["increment"]):
        model.learn(total_timesteps=limits["increment"], reset_num_timesteps=False)
        curve.append((model.num_timesteps, check(act, task, observed, shape=shape)))
        if curve[-1][1] >= row["target"]:
            break
    reached = next((steps for steps, reward in curve if reward >= row["target"]), None)
    return {"learner": learner, "task": name, "seed": seed, "target": row["target"], "reached_at": reached,
            "best": max(r for _, r in curve), "curve": curve, "wall_s": time.perf_counter() - start}


def summary(stream: dict, runs: list[dict], tasks: list[str]) -> dict:
    """Steps to the target per task and learner (mean over seeds; a miss counts the cap), and the savings."""
    cap = stream["limits"]["cap"]
    rows = {r["task"]: r for r in stream["rows"]}
    per_task = {}
    for name in tasks:
        steps = {"library": rows[name]["steps"]["library"], "ours": rows[name]["steps"]["scratch"]}
        missed = {}
        for learner in sorted({r["learner"] for r in runs}):
            mine = [r for r in runs if r["task"] == name and r["learner"] == learner]
            if mine:
                steps[learner] = float(np.mean([r["reached_at"] or cap for r in mine]))
                missed[learner] = sum(r["reached_at"] is None for r in mine)
        per_task[name] = {"steps": steps, "missed": missed}
    learners = [k for k in next(iter(per_task.values()))["steps"] if k != "library"]
    totals = {k: sum(t["steps"][k] for t in per_task.values()) for k in ["library", *learners]}
    best = min(learners, key=lambda k: totals[k])
    oracle = sum(min(t["steps"][k] for k in learners) for t in per_task.values())
    return {"tasks": tasks, "per_task": per_task, "totals": totals, "best_learner": best,
            "saving_against_best": totals[best] / totals["library"] if totals["library"] else None,
            "oracle": oracle, "saving_against_oracle": oracle / totals["library"] if totals["library"] else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stream-json", required=True, help="the stream experiment's --json output (or a "
                        "stored result, docs/results/NAME.json)")
    parser.add_argument("--tasks", nargs="+", default=None, help="default: every task, or --compounds")
    parser.add_argument("--compounds", action="store_true", help="only the stream's compounds")
    parser.add_argument("--learners", nargs="+", default=["sb3-a2c", "sb3-ppo"], choices=["sb3-a2c", "sb3-ppo"])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="out/stream_peers.json")
    parser.add_argument("--runs", help="a former --out: summarize its runs against --stream-json, training nothing")
    args = parser.parse_args()
    data = json.loads(Path(args.stream_json).read_text())
    stream = data.get("result", data)  # a stored result wraps the experiment's JSON
    source = Path(args.stream_json)
    if "result" in data:
        source = Path(tempfile.mkstemp(suffix=".json")[1])
        source.write_text(json.dumps(stream))
    tasks = args.tasks or [r["task"] for r in stream["rows"] if not args.compounds or r["kind"] != "primitive"]
    jobs = [(learner, str(source), name, seed) for name in tasks for learner in args.learners
            for seed in range(args.seeds)]
    start = time.perf_counter()
    if args.runs:
        runs = [r for r in json.loads(Path(args.runs).read_text())["runs"] if r["task"] in tasks]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            runs = list(pool.map(peer, jobs))
    out = summary(stream, runs, tasks) | {"runs": runs, "wall_s": time.perf_counter() - start,
                                         "stream": stream["stream"], "scale": stream["scale"]["name"]}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    for name, t in out["per_task"].items():
        print(name, {k: round(v) for k, v in t["steps"].items()}, {k: v for k, v in t["missed"].items() if v})
    print("totals", {k: round(v) for k, v in out["totals"].items()}, "best", out["best_learner"],
          f"saving against the best {out['saving_against_best']:.2f}x, against the oracle "
          f"{out['saving_against_oracle']:.2f}x; {out['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
