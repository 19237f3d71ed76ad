"""One callback protocol for the learners, in Stable-Baselines3's manner: ``learn`` calls each hook at a labelled
phase, and checkpointing, stopping, logging and progress are callbacks like a user's own.

Order within a run: ``on_training_start`` (a checkpoint resumes there), then for each update ``should_stop``,
the rollout and the gradient step, ``on_update``; after each episode ``on_episode_end``; on Ctrl-C (or a stop)
``on_interrupt``, whose callbacks may save the learner as it stood at the last episode boundary.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from lifelong.agents.logger import EpisodeRecord, TrainingLogger, UpdateRecord

if TYPE_CHECKING:
    from lifelong.agents.on_policy import OnPolicy, Progress


class Callback:
    """The hooks a learner calls; each does nothing unless overridden."""

    def on_training_start(self, learner: OnPolicy) -> None:
        """Before the first update (of a fresh run, or of a resumed one)."""

    def should_stop(self) -> bool:
        """Checked before every update: True stops the run as Ctrl-C does."""
        return False

    def on_update(self, record: UpdateRecord) -> None:
        """After every gradient step (or, for PPO, every rollout's epochs)."""

    def on_episode_end(self, record: EpisodeRecord, episodes: int) -> None:
        """After every episode, ``episodes`` being the run's total."""

    def on_interrupt(self, learner: OnPolicy, progress: Progress) -> str | None:
        """The run stopped; the learner is back at its last episode boundary. Return where it was saved, if
        this callback saved it."""
        return None


class CallbackList(Callback):
    """Several callbacks as one, called in order. The per-update hooks call only the callbacks that define
    them: an update is a fraction of a millisecond, and a loop over no-ops would show in ``bench train``."""

    def __init__(self, callbacks: Sequence[Callback]) -> None:
        self.callbacks = list(callbacks)
        self.stoppers = [c for c in self.callbacks if type(c).should_stop is not Callback.should_stop]
        self.update_listeners = [c for c in self.callbacks if type(c).on_update is not Callback.on_update]

    @property
    def wants_updates(self) -> bool:
        return bool(self.update_listeners)

    def on_training_start(self, learner: OnPolicy) -> None:
        for c in self.callbacks:
            c.on_training_start(learner)

    def should_stop(self) -> bool:
        for c in self.stoppers:
            if c.should_stop():
                return True
        return False

    def on_update(self, record: UpdateRecord) -> None:
        for c in self.update_listeners:
            c.on_update(record)

    def on_episode_end(self, record: EpisodeRecord, episodes: int) -> None:
        for c in self.callbacks:
            c.on_episode_end(record, episodes)

    def on_interrupt(self, learner: OnPolicy, progress: Progress) -> str | None:
        saved = [c.on_interrupt(learner, progress) for c in self.callbacks]
        return next((s for s in saved if s is not None), None)


class Checkpoint(Callback):
    """Resume from ``path`` if it exists; save there when the run is interrupted."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def on_training_start(self, learner: OnPolicy) -> None:
        if self.path.exists():
            learner.progress = learner.resume_from(self.path)

    def on_interrupt(self, learner: OnPolicy, progress: Progress) -> str | None:
        learner.save_to(self.path, progress)
        return str(self.path)


class StopWhen(Callback):
    """Stop the run once ``stop()`` turns true (a pool worker's shared stop flag)."""

    def __init__(self, stop: Callable[[], bool]) -> None:
        self.stop = stop

    def should_stop(self) -> bool:
        return self.stop()


class LogTo(Callback):
    """Hand every record to a :class:`~lifelong.agents.logger.TrainingLogger` (CSV, TensorBoard); its owner
    closes it."""

    def __init__(self, logger: TrainingLogger) -> None:
        self.logger = logger

    def on_training_start(self, learner: OnPolicy) -> None:
        self.logger.resume(learner.progress.episode)

    def on_update(self, record: UpdateRecord) -> None:
        self.logger.update(record)

    def on_episode_end(self, record: EpisodeRecord, episodes: int) -> None:
        self.logger.episode(record)


class ProgressBar(Callback):
    """``report(episode, episodes, reward)`` after each episode (what the CLI's progress bar shows)."""

    def __init__(self, report: Callable[[int, int, float], None]) -> None:
        self.report = report

    def on_episode_end(self, record: EpisodeRecord, episodes: int) -> None:
        self.report(record.episode, episodes, record.reward)
