"""The on-policy learners' base, shaped like Stable-Baselines3's: ``learn()`` -> ``collect_rollouts()`` ->
``train()``, on the batched world (or any Gymnasium vector env, :meth:`OnPolicy.on_env`).

Budgets are in the paper's units, episodes x steps per episode. An *episode* is a block of ``steps`` robot-steps
shared by the parallel robots (each robot runs ``steps / robots`` of them; robots are never reset between
episodes, since these are maintenance tasks). The episode's reward is the sum of the rewards of those steps: the
same sample count and the same scale as the paper's cumulative reward over one robot's 20,000-step episode.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar, NamedTuple

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from lifelong.agents.callbacks import Callback, CallbackList, Checkpoint, LogTo, ProgressBar, StopWhen
from lifelong.agents.config import A2CConfig, Budget, ProgressCallback, TrainResult
from lifelong.agents.logger import EpisodeRecord, TrainingLogger, UpdateRecord
from lifelong.agents.networks import (
    NumpyForward,
    architecture,
    copy_into,
    initial_networks,
    robot_head,
    sample_policy,
)
from lifelong.agents.spec import LOG_STD
from lifelong.agents.update import FlatParameters, Losses, Optimizer
from lifelong.arenas import ArenaSpec, EPuckVectorEnv
from lifelong.errors import InputError, Interrupted, TrainingFailed
from lifelong.numerics import portable_math as pm
from lifelong.representation import feature_indices
from lifelong.rewards import load_reward_state, reward_state
from lifelong.tasks import RewardFunction


@dataclass
class Progress:
    episode: int
    rewards: list[float] = field(default_factory=list)
    elapsed: float = 0.0
    """Seconds the run took before it was interrupted (a resumed run's wall time adds them)."""


class _Snapshot(NamedTuple):
    """The learner at an episode boundary: what Ctrl-C saves, so that the resumed run is the uninterrupted one."""

    progress: Progress
    params: np.ndarray
    moments: tuple[np.ndarray, np.ndarray, int]
    rng: dict
    world: dict
    x: np.ndarray
    reward: dict[str, np.ndarray]
    """The reward's per-robot memory (empty for a plain function)."""


class OnPolicy:
    """An on-policy learner for one task in one arena: the loop (:meth:`learn`), one rollout with hooks for what
    a learner keeps, the snapshot at each episode's end, and checkpoints. A2C and PPO are its two subclasses; a
    learner of its kind implements :meth:`_finish_rollout` and :meth:`train`.

    Args:
        reward_fn: the task's batched reward.
        arena: where it trains.
        features: the input features (representation) of its networks.
        config: hyperparameters.
        seed: seeds the networks, the sampling and the robots' starts; same seed, same weights.
        init: optional (actor, critic) state dicts to start from (fine-tuning, task arithmetic).
    """

    Config: ClassVar[type[A2CConfig]]
    """The configuration this learner takes by default (:meth:`on_env`)."""

    def __init__(self, reward_fn: RewardFunction, arena: ArenaSpec, features: tuple[str, ...],
                 config: A2CConfig = A2CConfig(), seed: int = 0,
                 init: tuple[dict, dict] | None = None) -> None:
        env = EPuckVectorEnv(config.robots, arena, reward_fn=reward_fn, full_state=True)
        self._setup(env, features, feature_indices(features, env.world.features), robot_head(arena.robot_name),
                    f"the {arena.robot_name}", config, seed, init)

    @classmethod
    def on_env(cls, env, config: A2CConfig | None = None, seed: int = 0, features: Sequence[str] | None = None,
               init: tuple[dict, dict] | None = None) -> OnPolicy:
        """The learner on any Gymnasium vector env with a flat Box observation and Discrete or Box actions
        (docs/api.md, "Learners on your own environment"). The env's sub-environments are the robots (the
        configuration's ``robots`` becomes ``env.num_envs``); ``features`` names the observation's columns
        (default ``obs0``, ``obs1``, ...). An episode that ends (terminated or truncated) stops its return there;
        the env must reset a finished sub-environment in the same step (``autoreset_mode=SAME_STEP``), so that
        no transition spans two episodes. Box actions are drawn unclipped and clipped to the space for the env.
        Checkpoints need lifelong's own worlds, so ``learn`` takes none here."""
        from dataclasses import replace

        from gymnasium import spaces

        from lifelong.agents.spec import categorical, gaussian

        obs_space, act_space = env.single_observation_space, env.single_action_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise InputError(f"the learner reads a flat Box observation, got {obs_space}: flatten it first "
                             "(gymnasium.wrappers.vector.FlattenObservation)")
        if isinstance(act_space, spaces.Discrete):
            head = categorical(int(act_space.n))
        elif isinstance(act_space, spaces.Box) and len(act_space.shape) == 1:
            head = gaussian(act_space.shape[0], act_space.low, act_space.high)
        else:
            raise InputError(f"the learner acts in a Discrete or a flat Box action space, got {act_space}")
        mode = str(env.metadata.get("autoreset_mode", ""))
        if "SAME_STEP" not in mode:
            raise InputError(f"the env resets a finished sub-environment {mode or 'in an unknown way'}; make it "
                             "with autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP (vector_kwargs= in "
                             "gymnasium.make_vec), so that no transition spans two episodes")
        width = obs_space.shape[0]
        names = tuple(features) if features is not None else tuple(f"obs{i}" for i in range(width))
        if len(names) != width:
            raise InputError(f"features names {len(names)} columns; the observation has {width}")
        config = replace(config or cls.Config(), robots=env.num_envs)
        learner = cls.__new__(cls)
        learner._setup(env, names, np.arange(width), head, "this env", config, seed, init)
        if isinstance(act_space, spaces.Box):
            learner._clip = (act_space.low.astype(np.float32), act_space.high.astype(np.float32))
        return learner

    _clip: tuple[np.ndarray, np.ndarray] | None = None
    """A Box action space's bounds, which a draw is clipped to for the env (:meth:`on_env`); None for our envs,
    whose robots clip."""

    def _setup(self, env, features: tuple[str, ...], columns: np.ndarray, head, where: str, config: A2CConfig,
               seed: int, init: tuple[dict, dict] | None) -> None:
        torch.set_num_threads(1)
        torch.manual_seed(seed)
        self.config, self.seed, self.features = config, seed, features
        self.env = env
        self.columns = columns
        self.continuous = head.kind == "gaussian"
        if init is not None and (LOG_STD in init[0]) != self.continuous:
            kind = "a Gaussian head (continuous actions)" if LOG_STD in init[0] else "discrete actions"
            raise InputError(f"a skill with {kind} cannot train on {where}, whose actions are "
                             f"{'continuous' if self.continuous else 'discrete'}: a skill acts only on its own robot")
        self.actor, self.critic = initial_networks(features, config.hidden, seed, head,
                                                     weight_init=config.weight_init)
        if init is not None:
            copy_into(self.actor, init[0])
            copy_into(self.critic, init[1])
        self.params = FlatParameters(self.actor, self.critic)
        self.optimizer = Optimizer(config.optimizer, self.params, config.learning_rate, config.max_grad_norm,
                                   config.grad_clip)
        self._actor_np, self._critic_np = NumpyForward(self.actor), NumpyForward(self.critic)
        self.rng = np.random.default_rng(seed)
        obs, _ = self.env.reset(seed=seed * 1000)
        self._x = obs[:, self.columns].astype(np.float32)

    # --- the loop -------------------------------------------------------------------------------------------

    def learn(self, budget: Budget, callback: ProgressCallback | None = None,
              checkpoint: str | Path | None = None, logger: TrainingLogger | None = None,
              stop: Callable[[], bool] | None = None, callbacks: Sequence[Callback] = ()) -> TrainResult:
        """Train for ``budget``, calling ``callbacks`` (:mod:`lifelong.agents.callbacks`) at each phase.

        The other arguments are the usual callbacks by their short names: ``callback(episode, episodes,
        reward)`` after each episode, ``checkpoint`` (resume from it if it exists; saved on Ctrl-C, or when
        ``stop()`` turns true, then :class:`Interrupted` is raised), ``logger`` told every update and episode.
        The checkpoint holds the learner as it stood after the last finished episode (networks, optimizer,
        robots, every RNG), so an interrupted and resumed run ends with the same weights as one never
        interrupted; the wall time it reports covers both parts.
        """
        if checkpoint is not None and not self._world_state():
            raise InputError("a checkpoint restores lifelong's own world; a learner on an env of your own "
                             "(A2C.on_env) trains without one")
        standard = [Checkpoint(checkpoint) if checkpoint is not None else None, StopWhen(stop) if stop else None,
                    LogTo(logger) if logger is not None else None, ProgressBar(callback) if callback else None]
        hooks = CallbackList([*callbacks, *(c for c in standard if c is not None)])
        start = time.perf_counter()
        self.progress = Progress(0)
        hooks.on_training_start(self)  # a checkpoint resumes here
        updates = self.config.updates(budget.steps)
        boundary = self._snapshot(self.progress)
        try:
            for episode in range(self.progress.episode, budget.episodes):
                boundary = self._episode(episode, budget, updates, hooks)
        except KeyboardInterrupt:
            self._restore(boundary)  # drop the unfinished episode: resuming replays it exactly
            boundary.progress.elapsed = self.progress.elapsed + time.perf_counter() - start  # all the time it took
            saved = hooks.on_interrupt(self, boundary.progress)
            if saved is None:
                raise Interrupted("training interrupted; no checkpoint path was given") from None
            raise Interrupted(f"training interrupted after {boundary.progress.episode} episodes", saved) from None
        return TrainResult(
            actor={k: v.clone() for k, v in self.actor.state_dict().items()},
            critic={k: v.clone() for k, v in self.critic.state_dict().items()},
            architecture=architecture(self.actor), episode_rewards=self.progress.rewards,
            steps=budget.episodes * self.config.trained_steps(budget.steps),
            wall_time=self.progress.elapsed + time.perf_counter() - start)

    def _episode(self, episode: int, budget: Budget, updates: int, hooks: CallbackList) -> _Snapshot:
        """One episode of ``updates`` updates, each: rollout (with its bootstrapped returns), update, log.
        Returns the learner at the episode's end, which an interrupt goes back to."""
        samples = self.config.robots * self.config.n_steps
        total, started = 0.0, time.perf_counter()
        for u in range(updates):
            if hooks.should_stop():
                raise KeyboardInterrupt
            rollout = self.collect_rollouts()
            total += float(rollout.rewards.sum())
            losses = self.train(rollout)
            if hooks.wants_updates:
                done = episode * updates + u + 1
                hooks.on_update(UpdateRecord(episode + 1, done, done * samples, losses.policy, losses.value,
                                             losses.entropy, losses.explained_variance, self.config.learning_rate))
        # an episode's reward is the sum over its budget.steps robot-steps, the paper's scale; its updates
        # collected updates x samples of them, which the rounding of `updates` makes differ from budget.steps,
        # so the sum is rescaled to the episode's nominal length
        self.progress.rewards.append(total * budget.steps / (updates * samples))
        self.progress.episode = episode + 1
        boundary = self._snapshot(self.progress)
        seconds = time.perf_counter() - started
        hooks.on_episode_end(EpisodeRecord(episode + 1, (episode + 1) * updates * samples, self.progress.rewards[-1],
                                           updates * samples / seconds), budget.episodes)
        return boundary

    def collect_rollouts(self):
        """Run every robot ``n_steps`` steps with the current policy; the learner adds what it keeps of each
        step (:meth:`_rollout_buffers`, :meth:`_act`) and what it makes of the whole (:meth:`_finish_rollout`)."""
        n, robots = self.config.n_steps, self.config.robots
        obs = np.empty((n, robots, len(self.columns)), np.float32)
        actions = self._action_buffer(n)
        rewards, ended = np.empty((n, robots)), np.zeros((n, robots), bool)
        extra = self._rollout_buffers(n)
        for t in range(n):
            obs[t] = self._x
            actions[t] = self._act(t, self._x, extra)
            state, rewards[t], ended[t] = self._step(actions[t])
            self._x = state[:, self.columns].astype(np.float32)
        if not np.isfinite(rewards).all():
            raise TrainingFailed("the task's reward returned NaN or inf; no weights were kept")
        stops = ended.any(axis=1) if ended.any() else None  # our tasks never end: no mask on the hot path
        return self._finish_rollout(obs, actions, rewards, ended, stops, extra)

    def _rollout_buffers(self, n: int) -> dict[str, np.ndarray]:
        """Arrays of ``n`` steps the learner fills as the rollout runs (PPO: values, log-probabilities)."""
        return {}

    def _act(self, t: int, x: np.ndarray, extra: dict[str, np.ndarray]) -> np.ndarray:
        """Step ``t``'s actions in states ``x``, recording in ``extra`` what the learner keeps of them."""
        return self._draw(x)[0]

    def _finish_rollout(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, ended: np.ndarray,
                        stops: np.ndarray | None, extra: dict[str, np.ndarray]):
        """The rollout as the learner's update takes it. ``stops``: the steps at which some episode ended (None
        when none did), ``ended`` which robots' did."""
        raise NotImplementedError

    def train(self, rollout) -> Losses:
        """The learner's update from one rollout."""
        raise NotImplementedError

    def _step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step of every robot: (observations, rewards, whether each one's episode ended)."""
        state, rewards, terminated, truncated, _ = self.env.step(
            actions if self._clip is None else np.clip(actions, *self._clip))
        return state, rewards, terminated | truncated

    def _action_buffer(self, n: int) -> np.ndarray:
        """(n, robots) action indices, or (n, robots, dim) continuous actions."""
        if self.continuous:
            return np.empty((n, self.config.robots, self.env.single_action_space.shape[0]), np.float32)
        return np.empty((n, self.config.robots), np.int64)

    def _draw(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One action per robot from the current policy, and the policy's output it was drawn from (logits, or
        a Gaussian's mean: the unclipped draw is what the update sees; the robot clips it)."""
        if self.continuous:
            mean = self._actor_np(x)
            noise = pm.standard_normal(self.rng, mean.shape)
            std = pm.exp_array(self.params.actor.log_std.astype(np.float64))
            return (mean + std * noise).astype(np.float32), mean
        return sample_policy(self._actor_np, x, self.rng), None

    def _flat_actions(self, actions: np.ndarray) -> np.ndarray:
        return actions.reshape(-1, actions.shape[-1]) if self.continuous else actions.reshape(-1)

    # --- checkpoints ----------------------------------------------------------------------------------------

    def _snapshot(self, state: Progress) -> _Snapshot:
        opt = self.optimizer
        return _Snapshot(Progress(state.episode, list(state.rewards), state.elapsed), self.params.data.copy(),
                         (opt.m.copy(), opt.v.copy(), opt.steps), self.rng.bit_generator.state,
                         self._world_state(), self._x.copy(), reward_state(getattr(self.env, "reward_fn", None)))

    def _restore(self, snap: _Snapshot) -> None:
        self.params.data[:] = snap.params  # the networks' parameters are views of this buffer
        m, v, self.optimizer.steps = snap.moments
        self.optimizer.m[:], self.optimizer.v[:] = m, v
        self.rng.bit_generator.state = snap.rng
        if snap.world:
            self.env.world.set_state(snap.world)
        self._x = snap.x.copy()
        load_reward_state(getattr(self.env, "reward_fn", None), snap.reward)

    def _world_state(self) -> dict:
        """Where our world's robots and RNGs stand; empty on an env of a user's own (:meth:`on_env`), which has
        none to save: a checkpoint refuses it, and an interrupt keeps the networks' episode boundary only."""
        world = getattr(self.env, "world", None)
        return world.get_state() if world is not None else {}

    def save_to(self, path: str | Path, state: Progress) -> None:
        """Networks, optimizer moments, progress, and where the robots and every RNG stand."""
        world = self._world_state()
        if not world:
            raise InputError("a checkpoint restores lifelong's own world; a learner on an env of your own "
                             "(A2C.on_env) trains without one")
        tensors = {f"actor.{k}": v for k, v in self.actor.state_dict().items()}
        tensors |= {f"critic.{k}": v for k, v in self.critic.state_dict().items()}
        tensors |= {"optimizer.m": torch.from_numpy(self.optimizer.m),
                    "optimizer.v": torch.from_numpy(self.optimizer.v), "obs": torch.from_numpy(self._x)}
        tensors |= {f"world.{k}": torch.from_numpy(world[k]) for k in ("poses", "blue", "blue_heading", "steps")}
        tensors |= {f"reward.{k}": torch.from_numpy(np.ascontiguousarray(v))
                    for k, v in reward_state(self.env.reward_fn).items()}
        meta = {"episode": str(state.episode), "rewards": ",".join(map(repr, state.rewards)),
                "elapsed": repr(state.elapsed),
                "optimizer_steps": str(self.optimizer.steps), "config": repr(asdict(self.config)),
                "rng": json.dumps(self.rng.bit_generator.state), "world.rngs": json.dumps(world["rngs"])}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_file(tensors, str(path), metadata=meta)

    def resume_from(self, path: str | Path) -> Progress:
        from safetensors import safe_open

        if not self._world_state():
            raise InputError("a checkpoint restores lifelong's own world; a learner on an env of your own "
                             "(A2C.on_env) trains without one")
        tensors = load_file(str(path))
        copy_into(self.actor, _under("actor.", tensors))
        copy_into(self.critic, _under("critic.", tensors))
        with safe_open(str(path), "pt") as f:
            meta = f.metadata()
        self.optimizer.m[:] = tensors["optimizer.m"].numpy()
        self.optimizer.v[:] = tensors["optimizer.v"].numpy()
        self.optimizer.steps = int(meta["optimizer_steps"])
        world = {k: tensors[f"world.{k}"].numpy() for k in ("poses", "blue", "blue_heading", "steps")}
        self.env.world.set_state(world | {"rngs": json.loads(meta["world.rngs"])})
        load_reward_state(self.env.reward_fn, {k: v.numpy() for k, v in _under("reward.", tensors).items()})
        self.rng.bit_generator.state = json.loads(meta["rng"])
        self._x = tensors["obs"].numpy().copy()
        rewards = [float(r) for r in meta["rewards"].split(",") if r]
        return Progress(int(meta["episode"]), rewards, float(meta.get("elapsed", 0.0)))


def _under(prefix: str, tensors: dict) -> dict:
    """The checkpoint's tensors saved under ``prefix`` (``actor.``, ``critic.``, ``reward.``), by their own names."""
    return {k.removeprefix(prefix): v for k, v in tensors.items() if k.startswith(prefix)}
