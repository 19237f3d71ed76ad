"""Our PPO against Stable-Baselines3's PPO at equal steps, on the same environment, network and batch.

For each task and seed, both learners train for the same robot-steps in the task's training arena (32 robots,
64 steps a robot per rollout, minibatches of 64, 10 epochs, lr 3e-4, clip 0.2, GAE lambda 0.95, entropy 0,
discount 0.9, the 12-32-3 LeakyReLU networks). SB3's actor is then copied into our network form (its
``policy_net`` and ``action_net`` are our two layers) and both are tested on the same unseen seeds (10 trials x
2 x 2,000 steps from seed 30,000) on the task's reward, in the task's test arena, beside the random policy.

Backs: docs/performance.md, "PPO", the reward-at-equal-steps table.

Run: python studies/ppo_vs_sb3.py --tasks p1 C4 --seeds 5 --steps 100000
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import torch
from lifelong.arenas import EPuckEnv

from lifelong import PPO, Budget, PPOConfig, builtin_tasks
from lifelong.measure.trials import RANDOM, Policy, evaluate_trials
from lifelong.representation import FULL, features_for

TEST_SEED, TRIALS, EPISODES, STEPS = 30_000, 10, 2, 2_000


def config(robots: int = 32) -> PPOConfig:
    return PPOConfig(robots=robots)


def ours(task: str, seed: int, steps: int) -> dict:
    torch.set_num_threads(1)
    spec = builtin_tasks()[task]
    features = features_for(FULL, spec.features)
    result = PPO(spec.reward_function(), spec.arena(), features, config(), seed=seed).learn(Budget(1, steps))
    return {"actor": result.actor, "architecture": result.architecture, "features": features}


def sb3(task: str, seed: int, steps: int) -> dict:
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    spec, c = builtin_tasks()[task], config()
    features = features_for(FULL, spec.features)
    reward = spec.reward_function()
    venv = DummyVecEnv([lambda: EPuckEnv(spec.arena(), reward_fn=reward) for _ in range(c.robots)])
    model = SB3PPO("MlpPolicy", venv, n_steps=c.n_steps, batch_size=c.batch_size, n_epochs=c.n_epochs,
                   learning_rate=c.learning_rate, clip_range=c.clip_range, gae_lambda=c.gae_lambda, gamma=c.gamma,
                   ent_coef=c.entropy_coef, device="cpu", seed=seed,
                   policy_kwargs={"net_arch": {"pi": [c.hidden], "vf": [c.hidden]},
                                  "activation_fn": torch.nn.LeakyReLU})
    model.set_logger(Logger(None, []))
    model.learn(total_timesteps=steps)
    p = model.policy
    actor = {"0.weight": p.mlp_extractor.policy_net[0].weight.detach().clone(),
             "0.bias": p.mlp_extractor.policy_net[0].bias.detach().clone(),
             "2.weight": p.action_net.weight.detach().clone(), "2.bias": p.action_net.bias.detach().clone()}
    # the single env observes every registered feature in order; our features for the task are a prefix-free
    # selection of the same columns, so SB3's input columns are the env's
    env_features = EPuckEnv(spec.arena()).features
    keep = [env_features.index(f) for f in features]
    actor["0.weight"] = actor["0.weight"][:, keep]
    arch = {"type": "mlp-leakyrelu", "inputs": len(features), "hidden": c.hidden, "outputs": 3}
    return {"actor": actor, "architecture": arch, "features": features}


def run(job: tuple[str, str, int, int]) -> tuple[str, str, int, float]:
    who, task, seed, steps = job
    trained = (ours if who == "ours" else sb3)(task, seed, steps)
    spec = builtin_tasks()[task]
    policy = Policy(trained["actor"], trained["architecture"], trained["features"])
    arena = spec.resolve_arena(None)
    score = evaluate_trials([policy] * TRIALS, spec.reward_function(), arena, EPISODES, STEPS, TEST_SEED).mean
    return who, task, seed, score


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["p1", "C4"])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [(who, t, s, args.steps) for t in args.tasks for s in range(args.seeds) for who in ("ours", "sb3")]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, jobs))
    print(f"| task | random | our PPO (mean ± std over {args.seeds} seeds) | SB3 PPO | ours − SB3 |")
    print("| --- | --- | --- | --- | --- |")
    for t in args.tasks:
        spec = builtin_tasks()[t]
        random = evaluate_trials([RANDOM] * TRIALS, spec.reward_function(), spec.resolve_arena(None), EPISODES, STEPS,
                                 TEST_SEED).mean
        mine = np.array([r[3] for r in results if r[0] == "ours" and r[1] == t])
        theirs = np.array([r[3] for r in results if r[0] == "sb3" and r[1] == t])
        print(f"| {t} | {random:.1f} | {mine.mean():.1f} ± {mine.std():.1f} | {theirs.mean():.1f} ± {theirs.std():.1f} "
              f"| {mine.mean() - theirs.mean():+.1f} |")


if __name__ == "__main__":
    main()
