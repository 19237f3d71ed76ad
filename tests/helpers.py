"""What many tests share: the one in-process CLI runner, a database snapshot to prove a refusal left it
byte-identical, a tiny experiment scale, and a small trained library."""

from __future__ import annotations

import hashlib
from pathlib import Path

from lifelong.cli.main import app
from typer.testing import CliRunner

from lifelong import Budget, Library
from lifelong.experiments import Scale


def invoke(db: Path | str, *args: str, **kwargs):
    """``lifelong --db DB ARGS...`` in this process (typer's CliRunner: exit code and output, no traceback)."""
    return CliRunner().invoke(app, ["--db", str(db), *args], **kwargs)


def snapshot(folder: Path) -> dict[str, str]:
    """Every file in ``folder`` by name, with its sha256 (a refusal must not add, change or remove one)."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def tiny_scale(episodes: int = 1, steps: int = 256, trials: int = 2, test_episodes: int = 1,
               test_steps: int = 50, **other) -> Scale:
    """An experiment scale small enough for a test; register it with ``monkeypatch.setitem(SCALES, "tiny", ...)``."""
    return Scale("tiny", episodes, steps, trials, test_episodes, test_steps, **other)


def small_library(db: Path | str, tasks: tuple[str, ...] = ("p1", "p2", "p3"),
                  budget: Budget = Budget(1, 128)) -> Library:
    """A library holding one short skill of each of ``tasks``, trained in this process from one seed (so they
    share an initialization, as composition wants)."""
    lib = Library(str(db))
    lib.train_many(list(tasks), budget, executor="inline")
    return lib
