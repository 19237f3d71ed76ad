"""Which fine-tuning settings make a composed start cheap: the first 1-2 % of scratch's steps.

Fine-tuning a composed skill restarts the optimizer. RMSprop's second-moment estimate starts at zero, so its
first updates are sign-like steps of ``lr / sqrt(1 - alpha^k)``: 10x the learning rate at the first update,
still 2.4x at the twentieth, which is all a 2 % budget has at the paper scale (20 updates of 32 robots x 32
steps). This study fine-tunes method 1's C1, C3 and C4 skills with several settings for 1 % and 2 % of
scratch's 1M steps, next to scratch with the same steps, all on the same seeds, tested in Test_Arena_4.

Besides optimizer settings it tries changes to the learner or the start (see VARIANTS), run by putting
a subclass of A2C, registered as a learner of its own (``lifelong.register_learner``) for its runs:
- critic warm-up: on C3 and C4 the composed critic explains 0-20 % of the returns' variance at the first
  update (0.5-0.7 from the fourth; --explained-variance), so the actor's first steps follow noisy advantages.
  Extra critic-only gradient steps on each of the first rollouts fit it first, at no cost in robot-steps;
- advantages standardized per batch, as PPO does (the critic's bias then cancels);
- the actor's hidden layer frozen (train the output layer only: does fine-tuning wreck the averaged features?);
- fresh hidden units: the composed network widened by units of a fresh initialization whose output weights
  are zero (the same policy at the start, with room for features neither constituent has);
- sample reuse: PPO's clipped surrogate over several epochs of each rollout, so that 20 rollouts give more
  than 20 optimizer steps (the bar counts robot-steps, not updates); and the critic alone reusing samples;
- a more exploring start: method 1's logits divided by a temperature;
- another composed start (STARTS): method 2's or weight matching's skill instead of method 1's;
- the weights stored after fine-tuning: the mean of the last half's iterates (tail averaging), or the start
  plus 1.5 times the fine-tuning's change (extrapolated), and the learning rate decayed to zero;
- the best iterate: the weights whose own rollout earned the most reward (of all, or of the last half);
- restarts: every robot starts afresh every 128 or 320 steps (more varied situations, no robot stuck for long).

``--fine-tune-seeds`` fine-tunes every start again with other seeds (trial i's seed plus each offset), so a
label's mean can be told from the luck of one fine-tuning per trial.

Run (trains its own primitives and scratch skills at the paper scale; 2-3 min on 2 cores), as docs/results.md:
    python studies/fine_tune_settings.py out/ft_settings.db --trials 5 --settings default "rmsprop lr 3e-3" \
        "rmsprop lr 1e-3" "adam lr 1e-2" "adam lr 3e-3"
    python studies/fine_tune_settings.py out/ft_settings.db --trials 10 --settings default "lr 2e-2" "lr 3e-2" \
        "n_steps 8" "n_steps 16" "n_steps 8, lr 2e-2"
and, with 20 trials and 10 test episodes (about 10 min from a fresh database):
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "critic warm-up" "advantages normalized" "hidden layer frozen" "32 fresh units" "entropy 1e-2" "gamma 0.97" \
        "robots 64, n_steps 16" --per-trial --explained-variance
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "critic warm-up 5 x 20" "critic 3 extra steps a rollout" "PPO 4 epochs" "PPO 4 epochs x 4 minibatches" \
        "PPO 4 epochs, lr 3e-3" "PPO 4 epochs x 4 minibatches, lr 1e-3" "critic warm-up, PPO 4 epochs, lr 3e-3" \
        "start at T 1.5" "start at T 2"
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "m2 as the start" "m1-matched as the start"
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "tail average" "extrapolated x 1.5" "lr decayed to 0" --fine-tune-seeds 0 100 200 300
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "robots 16, n_steps 64" "robots 8, n_steps 128" "robots 16, n_steps 64, gamma 0.95" "entropy 6e-2" \
        "entropy 1e-1" --fine-tune-seeds 0 100 200 300
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "best iterate" "best iterate of the last half" --fine-tune-seeds 0 100 200 300
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "restarts every 128 steps" "restarts every 320 steps" --fine-tune-seeds 0 100 200 300
    python studies/fine_tune_settings.py out/ft_settings20.db --trials 20 --test-episodes 10 --settings default \
        "robots 16" "robots 8" --fine-tune-seeds 0 100 200 300
and on 20 new trials (trains trials 20-39's primitives and scratch skills; 7.5 min):
    cp out/ft_settings20.db out/ft_settings40.db
    python studies/fine_tune_settings.py out/ft_settings40.db --trials 40 --test-episodes 10 --settings default \
        "robots 16, n_steps 64" --fine-tune-seeds 0 100 200 300 --per-trial
and fewer robots per update (more updates, longer runs; 3-3.5 min a setting on that database):
    python studies/fine_tune_settings.py out/ft_settings40.db --trials 40 --test-episodes 10 --settings default \
        "robots 8" "robots 4" "robots 8, n_steps 16" "robots 8, lr 5e-3" "robots 8, lr 3e-3" "robots 4, lr 3e-3" \
        "robots 4, lr 5e-3" --fine-tune-seeds 0 100 200 300
and the best of them on 20 more new trials (trains trials 40-59's skills):
    cp out/ft_settings40.db out/ft_settings60.db
    python studies/fine_tune_settings.py out/ft_settings60.db --trials 60 --test-episodes 10 --settings default \
        "robots 4, lr 5e-3" --fine-tune-seeds 0 100 200 300 --per-trial
    python studies/fine_tune_settings.py out/ft_settings60.db --trials 60 --test-episodes 10 --settings default \
        "robots 4, lr 5e-3" "robots 4, lr 7e-3" "robots 2, lr 3.5e-3" --fine-tune-seeds 0 100 200 300
and changes on top of 4 robots at lr 5e-3 (22 min), and larger budgets (--fractions; 8 min), on the same trials:
    python studies/fine_tune_settings.py out/ft_settings60.db --trials 60 --test-episodes 10 --settings default \
        "robots 4, lr 5e-3" "robots 4, lr 5e-3, critic warm-up" "robots 4, lr 7e-3 decayed to 0" \
        "robots 4, n_steps 64, lr 5e-3" "robots 4, lr 5e-3, entropy 1e-2" "robots 4, lr 5e-3, tail average" \
        --fine-tune-seeds 0 100 200 300
    python studies/fine_tune_settings.py out/ft_settings60.db --trials 60 --test-episodes 10 --fractions 0.04 0.1 \
        --settings default "robots 4, lr 5e-3"
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
from collections.abc import Callable

import numpy as np
import torch

from lifelong import LEARNERS, Library, register_learner
from lifelong.agents.a2c import A2C
from lifelong.agents.config import A2CConfig, Budget, TrainResult
from lifelong.agents.logger import UpdateRecord
from lifelong.agents.networks import initial_networks
from lifelong.agents.update import Losses, a2c_gradients, categorical_log_prob
from lifelong.composition import operator
from lifelong.experiments import CompoundKey, Experiment, Group, RunTag, over_scratch, scale_named, summary
from lifelong.representation import FULL
from lifelong.rooms.scheduler import TrainJob
from lifelong.rooms.training import FineTuneRun, FineTuning, TrainRun

OWN = FineTuning()
"""Every setting is a change to the skills' own settings (the paper's: 32 robots, lr 0.01), not to the library's
default fine-tuning (``lifelong.FEW_ROBOTS``, itself the setting "robots 4, lr 5e-3"), so that "default" keeps
meaning the paper's settings and the stored runs keep their meaning."""
COMPOUNDS = ("C1", "C3", "C4")
FRACTIONS = (0.01, 0.02)
SETTINGS = {  # label -> A2CConfig fields replaced for fine-tuning
    "default": {},
    "rmsprop lr 3e-3": {"learning_rate": 0.003},
    "rmsprop lr 1e-3": {"learning_rate": 0.001},
    "adam lr 1e-2": {"optimizer": "adam"},
    "adam lr 3e-3": {"optimizer": "adam", "learning_rate": 0.003},
    "lr 2e-2": {"learning_rate": 0.02},
    "lr 3e-2": {"learning_rate": 0.03},
    "n_steps 8": {"n_steps": 8},
    "n_steps 16": {"n_steps": 16},
    "n_steps 8, lr 2e-2": {"n_steps": 8, "learning_rate": 0.02},
    "entropy 1e-2": {"entropy_coef": 0.01},
    "gamma 0.97": {"gamma": 0.97},
    "robots 64, n_steps 16": {"robots": 64, "n_steps": 16},
    "robots 16, n_steps 64": {"robots": 16, "n_steps": 64},
    "robots 8, n_steps 128": {"robots": 8, "n_steps": 128},
    "robots 16, n_steps 64, gamma 0.95": {"robots": 16, "n_steps": 64, "gamma": 0.95},
    "entropy 6e-2": {"entropy_coef": 0.06},
    "entropy 1e-1": {"entropy_coef": 0.1},
    "robots 16": {"robots": 16},
    "robots 8": {"robots": 8},
    "robots 4": {"robots": 4},
    "robots 8, n_steps 16": {"robots": 8, "n_steps": 16},
    "robots 8, lr 5e-3": {"robots": 8, "learning_rate": 0.005},
    "robots 8, lr 3e-3": {"robots": 8, "learning_rate": 0.003},
    "robots 4, lr 3e-3": {"robots": 4, "learning_rate": 0.003},
    "robots 4, lr 5e-3": {"robots": 4, "learning_rate": 0.005},
    "robots 4, lr 7e-3": {"robots": 4, "learning_rate": 0.007},
    "robots 2, lr 3.5e-3": {"robots": 2, "learning_rate": 0.0035},
    "robots 4, n_steps 64, lr 5e-3": {"robots": 4, "n_steps": 64, "learning_rate": 0.005},
    "robots 4, lr 5e-3, entropy 1e-2": {"robots": 4, "learning_rate": 0.005, "entropy_coef": 0.01},
}


class CriticWarmUp(A2C):
    """Before each of the first ``ROLLOUTS`` joint updates, ``STEPS`` critic-only gradient steps on the same
    rollout (the actor's gradient zeroed, so RMSprop leaves it where it is)."""

    ROLLOUTS, STEPS = 3, 10

    def train(self, rollout: A2C.Rollout) -> Losses:
        self._rollouts = getattr(self, "_rollouts", 0) + 1
        if self._rollouts <= self.ROLLOUTS:
            c, x = self.config, rollout.obs.reshape(-1, rollout.obs.shape[-1])
            for _ in range(self.STEPS):
                a2c_gradients(self.params, x, rollout.actions.reshape(-1),
                              rollout.returns.reshape(-1).astype(np.float32), c.entropy_coef, c.value_coef)
                self.params.grad[:self.params.split] = 0
                self.optimizer.step()
        return super().train(rollout)


class LongCriticWarmUp(CriticWarmUp):
    ROLLOUTS, STEPS = 5, 20


class CriticEpochs(CriticWarmUp):
    """Three critic-only steps on every rollout before the joint one: the critic reuses each sample, the
    actor does not."""

    ROLLOUTS, STEPS = 10**9, 3


class NormalizedAdvantages(A2C):
    """The actor's step follows each batch's advantages standardized (as PPO does), so a critic that is off by
    a constant no longer pushes every action taken one way; the critic still regresses on the returns."""

    def train(self, rollout: A2C.Rollout) -> Losses:
        c, p = self.config, self.params
        x, actions = rollout.obs.reshape(-1, rollout.obs.shape[-1]), rollout.actions.reshape(-1)
        returns = rollout.returns.reshape(-1).astype(np.float32)
        losses = a2c_gradients(p, x, actions, returns, c.entropy_coef, c.value_coef)
        critic_grad = p.grad[p.split:].copy()
        values = self._critic_np(x)[:, 0].astype(np.float32)
        advantages = returns - values
        advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        a2c_gradients(p, x, actions, values + advantages, c.entropy_coef, c.value_coef)  # the actor's half
        p.grad[p.split:] = critic_grad
        self.optimizer.step()
        return losses


class FrozenHidden(A2C):
    """The actor's first layer never moves: its gradient is zeroed before every optimizer step."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        step, grad = self.optimizer.step, self.params.actor_grad

        def masked() -> None:
            grad.weights[0][...] = 0
            grad.biases[0][...] = 0
            step()

        self.optimizer.step = masked


class SampleReuse(A2C):
    """PPO's clipped surrogate on A2C's rollouts: ``EPOCHS`` passes over each rollout in ``MINIBATCHES`` shuffled
    minibatches, so 2 % of scratch's steps (20 rollouts) give 80-320 optimizer steps instead of 20. Advantages
    are the first pass's ``R - V(s)``, held for the rollout; a sample whose probability ratio has left
    ``1 +/- CLIP`` in the direction its advantage pushes stops contributing to the actor's step."""

    EPOCHS, MINIBATCHES, CLIP = 4, 1, 0.2

    def train(self, rollout: A2C.Rollout) -> Losses:
        c, p = self.config, self.params
        x, actions = rollout.obs.reshape(-1, rollout.obs.shape[-1]), rollout.actions.reshape(-1)
        returns = rollout.returns.reshape(-1).astype(np.float32)
        rows = np.arange(len(x))
        old = categorical_log_prob(self._actor_np(x), actions)
        advantages = (returns - self._critic_np(x)[:, 0]).astype(np.float32)
        shuffle = np.random.default_rng(self.seed + 7919 * getattr(self, "_updates", 0))
        self._updates = getattr(self, "_updates", 0) + 1
        first = None
        for _ in range(self.EPOCHS):
            for batch in np.array_split(shuffle.permutation(rows) if self.MINIBATCHES > 1 else rows,
                                        self.MINIBATCHES):
                xb, ab = x[batch], actions[batch]
                losses = a2c_gradients(p, xb, ab, returns[batch], c.entropy_coef, c.value_coef)
                critic_grad = p.grad[p.split:].copy()
                ratio = np.exp(categorical_log_prob(self._actor_np(xb), ab) - old[batch])
                adv = advantages[batch]
                live = np.where(adv >= 0, ratio < 1 + self.CLIP, ratio > 1 - self.CLIP)
                values = self._critic_np(xb)[:, 0].astype(np.float32)
                # a2c_gradients' actor step follows (R - V); R = V + A r [live] makes it the clipped surrogate's
                a2c_gradients(p, xb, ab, values + (adv * ratio * live).astype(np.float32), c.entropy_coef,
                              c.value_coef)
                p.grad[p.split:] = critic_grad
                self.optimizer.step()
                first = first or losses
        return first


class SampleReuseMinibatches(SampleReuse):
    EPOCHS, MINIBATCHES = 4, 4


class WarmUpSampleReuse(CriticWarmUp, SampleReuse):
    """Critic warm-up, then PPO's epochs (CriticWarmUp.train hands on to SampleReuse.train)."""


class _FinalWeights(A2C):
    """Fine-tuning as A2C's, the weights it returns a function of the start and the iterates (``final``)."""

    def learn(self, budget: Budget, *args, **kwargs) -> TrainResult:
        start, self._iterates = self.params.data.copy(), []
        result = super().learn(budget, *args, **kwargs)
        self.params.data[:] = self.final(start, self._iterates)  # the networks' parameters are views of it
        return result._replace(actor={k: v.clone() for k, v in self.actor.state_dict().items()},
                               critic={k: v.clone() for k, v in self.critic.state_dict().items()})

    def train(self, rollout: A2C.Rollout) -> Losses:
        losses = super().train(rollout)
        self._iterates.append(self.params.data.copy())
        return losses

    def final(self, start: np.ndarray, iterates: list[np.ndarray]) -> np.ndarray:
        raise NotImplementedError


class TailAverage(_FinalWeights):
    """The mean of the iterates after each of the last half of the updates (less noise in the final weights)."""

    def final(self, start: np.ndarray, iterates: list[np.ndarray]) -> np.ndarray:
        return np.mean(iterates[len(iterates) // 2:], axis=0)


class Extrapolated(_FinalWeights):
    """The start plus ``LAMBDA`` times the fine-tuning's change (further along the direction it took)."""

    LAMBDA = 1.5

    def final(self, start: np.ndarray, iterates: list[np.ndarray]) -> np.ndarray:
        return start + self.LAMBDA * (iterates[-1] - start)


class BestIterate(A2C):
    """Keep the weights whose own rollout earned the most reward (free: the rollouts are collected anyway).

    The weights before update k collected rollout k; the last weights collected none, so they are never kept
    unless no rollout was collected. ``FROM`` skips the first share of updates (the start's own rollouts)."""

    FROM = 0.0

    def learn(self, budget: Budget, *args, **kwargs) -> TrainResult:
        self._scored: list[tuple[float, np.ndarray]] = []
        result = super().learn(budget, *args, **kwargs)
        candidates = self._scored[int(self.FROM * len(self._scored)):]
        if candidates:
            self.params.data[:] = max(candidates, key=lambda scored: scored[0])[1]
        return result._replace(actor={k: v.clone() for k, v in self.actor.state_dict().items()},
                               critic={k: v.clone() for k, v in self.critic.state_dict().items()})

    def train(self, rollout: A2C.Rollout) -> Losses:
        self._scored.append((float(rollout.rewards.mean()), self.params.data.copy()))
        return super().train(rollout)


class BestIterateLastHalf(BestIterate):
    FROM = 0.5


class Restarts(A2C):
    """Every robot starts afresh (a random start) every ``EVERY`` steps: more varied situations in 20 updates,
    and no robot spends the fine-tuning stuck where it got stuck. A multiple of n_steps, so a restart falls on
    a rollout's last step, whose return then bootstraps from the fresh start's value (a small bias)."""

    EVERY = 128

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.env.max_episode_steps = self.EVERY


class RestartsRarely(Restarts):
    EVERY = 320


class LinearDecay(A2C):
    """The learning rate falls linearly from the configured one to zero over the budget's updates."""

    def learn(self, budget: Budget, *args, **kwargs) -> TrainResult:
        c = self.config
        self._updates = budget.episodes * max(1, round(budget.steps / (c.robots * c.n_steps)))
        self._done, self._lr = 0, self.optimizer.lr
        return super().learn(budget, *args, **kwargs)

    def train(self, rollout: A2C.Rollout) -> Losses:
        self.optimizer.lr = self._lr * (1 - self._done / self._updates)
        self._done += 1
        return super().train(rollout)


def fresh_units(job: TrainJob, seed: int, units: int = 32) -> TrainJob:
    """``job`` starting from its networks widened by ``units`` hidden units of a fresh initialization (seed
    ``1000 + seed``), their output weights zero: the same functions at the start."""
    widened = []
    for state, net in zip(job.init, initial_networks(job.features, units, 1000 + seed)):
        new = net.state_dict()
        widened.append({"0.weight": torch.cat([state["0.weight"], new["0.weight"]]),
                        "0.bias": torch.cat([state["0.bias"], new["0.bias"]]),
                        "2.weight": torch.cat([state["2.weight"], torch.zeros_like(new["2.weight"])], 1),
                        "2.bias": state["2.bias"].clone()})
    return dataclasses.replace(job, init=tuple(widened),
                               config=dataclasses.replace(job.config, hidden=job.config.hidden + units))


def softened(job: TrainJob, seed: int, temperature: float) -> TrainJob:
    """``job`` starting from its actor's logits divided by ``temperature`` (> 1: a more exploring start)."""
    actor, critic = job.init
    actor = {**actor, "2.weight": actor["2.weight"] / temperature, "2.bias": actor["2.bias"] / temperature}
    return dataclasses.replace(job, init=(actor, critic))


def _unchanged(job: TrainJob, seed: int) -> TrainJob:
    return job


Start = Callable[[TrainJob, int], TrainJob]
"""A change to the fine-tuning job's start, given the trial's seed."""

VARIANTS: dict[str, tuple[type[A2C], Start, dict]] = {  # label -> (learner, start, A2CConfig fields replaced)
    "critic warm-up": (CriticWarmUp, _unchanged, {}),
    "critic warm-up 5 x 20": (LongCriticWarmUp, _unchanged, {}),
    "critic 3 extra steps a rollout": (CriticEpochs, _unchanged, {}),
    "advantages normalized": (NormalizedAdvantages, _unchanged, {}),
    "hidden layer frozen": (FrozenHidden, _unchanged, {}),
    "32 fresh units": (A2C, fresh_units, {}),
    "PPO 4 epochs": (SampleReuse, _unchanged, {}),
    "PPO 4 epochs x 4 minibatches": (SampleReuseMinibatches, _unchanged, {}),
    "PPO 4 epochs, lr 3e-3": (SampleReuse, _unchanged, {"learning_rate": 0.003}),
    "PPO 4 epochs x 4 minibatches, lr 1e-3": (SampleReuseMinibatches, _unchanged, {"learning_rate": 0.001}),
    "critic warm-up, PPO 4 epochs, lr 3e-3": (WarmUpSampleReuse, _unchanged, {"learning_rate": 0.003}),
    "start at T 1.5": (A2C, functools.partial(softened, temperature=1.5), {}),
    "start at T 2": (A2C, functools.partial(softened, temperature=2.0), {}),
    "tail average": (TailAverage, _unchanged, {}),
    "extrapolated x 1.5": (Extrapolated, _unchanged, {}),
    "lr decayed to 0": (LinearDecay, _unchanged, {}),
    "best iterate": (BestIterate, _unchanged, {}),
    "best iterate of the last half": (BestIterateLastHalf, _unchanged, {}),
    "restarts every 128 steps": (Restarts, _unchanged, {}),
    "restarts every 320 steps": (RestartsRarely, _unchanged, {}),
    "robots 4, lr 5e-3, critic warm-up": (CriticWarmUp, _unchanged, {"robots": 4, "learning_rate": 0.005}),
    "robots 4, lr 7e-3 decayed to 0": (LinearDecay, _unchanged, {"robots": 4, "learning_rate": 0.007}),
    "robots 4, lr 5e-3, tail average": (TailAverage, _unchanged, {"robots": 4, "learning_rate": 0.005}),
}


STARTS = {  # label -> the operator whose composed skill is fine-tuned (with the paper's settings) instead of m1's
    "m2 as the start": "2",
    "m1-matched as the start": "weight-matching",
}


def _share(f: float) -> str:
    """A budget share as tags and rows name it: whole percents as before (``2%``), others to a tenth (``1.5%``)."""
    return f"{f:.0%}" if abs(100 * f - round(100 * f)) < 1e-9 else f"{f:.1%}"


def _row(label: str) -> str:
    return label.removesuffix(" as the start") if label in STARTS else f"m1, {label}"


class _ExplainedVariance:
    """A training logger that keeps each update's explained variance of the critic."""

    def __init__(self) -> None:
        self.values: list[float] = []

    def resume(self, episode: int) -> None: ...

    def update(self, record: UpdateRecord) -> None:
        self.values.append(record.explained_variance)

    def episode(self, record: object) -> None: ...

    def close(self) -> None: ...


def explained_variance(lib: Library, skill: int, steps: int, seed: int) -> list[float]:
    """The critic's explained variance of the returns at each update of fine-tuning ``skill`` for ``steps``."""
    job = lib.trainer.fine_tune_job(FineTuneRun(skill, Budget(1, steps), seed, settings=OWN))
    log = _ExplainedVariance()
    A2C(job.task.reward_function(), job.task.arena(True), job.features, job.config, job.seed,
        init=job.init).learn(job.budget, logger=log)
    return log.values


def as_learner(cls: type[A2C], config: A2CConfig) -> A2CConfig:
    """``config`` as the configuration of the study's learner ``cls``, registered under its own name through
    the public seam (``lifelong.register_learner``): the scheduler then builds ``cls`` for these jobs, and the
    stored skills name it. A2C itself keeps its own configuration."""
    if cls is A2C:
        return config
    name = f"study-{cls.__name__}"
    if name not in LEARNERS:
        kind = dataclasses.make_dataclass(f"{cls.__name__}Config", [], bases=(A2CConfig,), frozen=True,
                                          namespace={"learner": name})
        kind.__module__ = __name__
        globals()[kind.__name__] = kind  # pickled by reference to this module when jobs go to workers
        register_learner(cls, kind)
    return LEARNERS[name].config(**{f.name: getattr(config, f.name) for f in dataclasses.fields(config)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db")
    parser.add_argument("--scale", default="paper", help="the experiment scale to train and test at")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--test-episodes", type=int, default=5)
    parser.add_argument("--per-trial", action="store_true", help="also print each trial's normalized score")
    parser.add_argument("--explained-variance", action="store_true",
                        help="also print the critic's explained variance at each update of fine-tuning with 2 %%")
    parser.add_argument("--fine-tune-seeds", nargs="+", type=int, default=[0], metavar="OFFSET",
                        help="fine-tune each trial's start once per offset, with the trial's seed plus it (default: 0)")
    parser.add_argument("--fractions", nargs="+", type=float, default=list(FRACTIONS), metavar="SHARE",
                        help="fine-tuning budgets as shares of scratch's steps (default: 0.01 0.02)")
    parser.add_argument("--settings", nargs="*", default=[*SETTINGS, *VARIANTS, *STARTS],
                        help="labels of SETTINGS, VARIANTS or STARTS to run")
    args = parser.parse_args()
    unknown = [label for label in args.settings if label not in {**SETTINGS, **VARIANTS, **STARTS}]
    if unknown:
        parser.error(f"unknown settings {unknown}: choose from {[*SETTINGS, *VARIANTS, *STARTS]}")
    lib = Library(args.db)
    scale = dataclasses.replace(scale_named(args.scale), trials=args.trials, test_episodes=args.test_episodes)
    exp = Experiment(lib, scale, "process", None)
    s, trials, total = exp.scale, range(exp.scale.trials), exp.scale.episodes * exp.scale.steps
    ops = {name: operator(name) for name in ["1", *(STARTS[label] for label in args.settings if label in STARTS)]}
    prim = exp.primitives(representations=sorted({op.representation for op in ops.values()}))
    scratch = exp.scratch(COMPOUNDS)
    composed = exp.composed_many([(c, op) for c in COMPOUNDS for op in ops.values()], prim)
    m1 = {c: composed[(c, "m1")] for c in COMPOUNDS}

    def bases_of(label: str, task: str) -> list[int]:
        return composed[(task, ops[STARTS.get(label, "1")].label)]

    def ft_tag(label: str, task: str, f: float, offset: int, trial: int) -> str:
        seeds = f"-seed+{offset}" if offset else ""  # offset 0 keeps the tags stored before the option existed
        return exp.tag(RunTag(s.name, task, f"ft-{label}-{_share(f)}{seeds}", trial))

    def ft_label(label: str, f: float, offset: int) -> str:
        return f"{_row(label)} @ {_share(f)}" + (f" (seed +{offset})" if offset else "")

    offsets, fractions = args.fine_tune_seeds, args.fractions
    for label in args.settings:
        cls, start, changes = VARIANTS.get(label, (A2C, _unchanged, SETTINGS.get(label, {})))
        jobs, bases = [], []
        for c in COMPOUNDS:
            for f in fractions:
                for offset in offsets:
                    for i, base in enumerate(bases_of(label, c)):
                        tag = ft_tag(label, c, f, offset, i)
                        if lib.skill_id_by_tag(tag) is None:
                            run = FineTuneRun(base, Budget(1, max(1, round(f * total))), i + offset, tag, OWN)
                            job = lib.trainer.fine_tune_job(run)
                            config = as_learner(cls, dataclasses.replace(job.config, **changes))
                            jobs.append(start(dataclasses.replace(job, config=config), i))
                            bases.append(base)
        if jobs:
            lib.trainer.run(jobs, "process", None, "fine-tuned", [[(b, "fine-tuned-from")] for b in bases])
    for f in fractions:
        budget = Budget(1, max(1, round(f * total)))
        lib.train_tagged([TrainRun(exp.tag(RunTag(s.name, c, f"scratch-{_share(f)}", i)), c, FULL, True, i)
                          for c in COMPOUNDS for i in trials], budget, "process", None, s.config)
    groups: dict[CompoundKey, Group] = {}
    for c in COMPOUNDS:
        groups[CompoundKey(c, "scratch", "scratch")] = Group(c, [scratch[RunTag.scratch(s.name, c, i)] for i in trials])
        groups[CompoundKey(c, "random", "random")] = Group(c, [None] * s.trials)
        for op in ops.values():
            groups[CompoundKey(c, "variant", f"{op.label} @ 0%")] = Group(c, composed[(c, op.label)])
        for f in fractions:
            groups[CompoundKey(c, "variant", f"scratch @ {_share(f)}")] = Group(
                c, [lib.skill_id_by_tag(exp.tag(RunTag(s.name, c, f"scratch-{_share(f)}", i))) for i in trials])
            for label in args.settings:
                for offset in offsets:
                    groups[CompoundKey(c, "variant", ft_label(label, f, offset))] = Group(
                        c, [lib.skill_id_by_tag(ft_tag(label, c, f, offset, i)) for i in trials])
    rewards = exp.test(groups)
    tested = {key: summary(r) for key, r in rewards.items()}
    print(f"normalized (x - random) / (scratch - random), Test_Arena_4, {s.trials} trials x "
          f"{s.test_episodes} x {s.test_steps} steps")
    labels = [k.label for k in groups if k.task == COMPOUNDS[0] and k.role == "variant"]

    def normalized(task: str, value: float) -> float:
        return over_scratch(tested, task, value)

    print(f"| start | {' | '.join(COMPOUNDS)} |\n| --- |{' --- |' * len(COMPOUNDS)}")
    for label in labels:
        cells = [f"{normalized(c, tested[CompoundKey(c, 'variant', label)]['mean']):.2f}" for c in COMPOUNDS]
        print(f"| {label} | {' | '.join(cells)} |")
    if len(offsets) > 1:
        print(f"\nover the {len(offsets)} fine-tuning seeds ({len(offsets) * s.trials} fine-tunings a cell): mean ± "
              "standard error, and the share of fine-tunings reaching 0.95")
        print(f"| fine-tuning | {' | '.join(COMPOUNDS)} |\n| --- |{' --- |' * len(COMPOUNDS)}")
        for label in args.settings:
            for f in fractions:
                cells = []
                for c in COMPOUNDS:
                    x = np.array([normalized(c, r.mean()) for o in offsets
                                  for r in rewards[CompoundKey(c, "variant", ft_label(label, f, o))]])
                    cells.append(f"{x.mean():.3f} ± {x.std(ddof=1) / np.sqrt(len(x)):.3f}, {(x >= 0.95).mean():.0%}")
                print(f"| {_row(label)} @ {_share(f)} | {' | '.join(cells)} |")
    if args.explained_variance:
        print("\nexplained variance of the composed critic, update by update, fine-tuning with 2 %:")
        for c in COMPOUNDS:
            for i in range(min(3, s.trials)):
                values = explained_variance(lib, m1[c][i], max(1, round(0.02 * total)), i)
                print(f"{c} trial {i}: {' '.join(f'{v:.2f}' for v in values)}")
    if args.per_trial:
        print("\nper trial, normalized:")
        for key, trial_rewards in rewards.items():
            if key.role == "variant":
                scores = " ".join(f"{normalized(key.task, r.mean()):.2f}" for r in trial_rewards)
                print(f"{key.task} {key.label}: {scores}")


if __name__ == "__main__":
    main()
