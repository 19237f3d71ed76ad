"""Who may use a checkpoint (or, for a SQLite knowledge base, train a run), and what an interrupted batch
had finished.

- A checkpoint belongs to one coordinator at a time: ``<checkpoint>.lock`` holds its pid and host. A second
  coordinator of the same run on the same knowledge base neither resumes it nor deletes it (the run's lease in
  the knowledge base makes it wait for the first's result: :meth:`lifelong.training.Trainer.run`). A lock whose
  holder died (same host, no such process) is taken over.
- An interrupted ``train`` records, beside its checkpoints, the runs of the batch that had finished and were
  stored (``batch-<digest>.json``). The same command reads it back and returns those skills instead of
  training them again, so the rerun ends with exactly the runs asked for, with or without ``--reuse``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
from collections.abc import Sequence
from pathlib import Path


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (another user's counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


RETRIES = 100
"""Tries a :meth:`Lock.acquire` makes: a dead holder's lock is taken over on the next, and a folder that another
coordinator's release removed between making it and creating the lock file is made again."""


class Lock:
    """The claim of one coordinator on one checkpoint (``<checkpoint>.lock``)."""

    def __init__(self, checkpoint: str | Path) -> None:
        self.path = Path(f"{checkpoint}.lock")
        self.holder: dict | None = None
        """Who holds it, where the claim failed."""

    def acquire(self) -> bool:
        """Take the lock; False (``holder`` set) where another live coordinator holds it."""
        mine = {"pid": os.getpid(), "host": socket.gethostname()}
        for _ in range(RETRIES):
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileNotFoundError:  # another's release removed the emptied folder between the two: again
                continue
            except FileExistsError:
                try:
                    held = json.loads(self.path.read_text())
                except (OSError, ValueError):
                    held = {}
                if held == mine:  # this process holds it already (another job of one batch): still ours
                    return True
                if held.get("host") == mine["host"] and not process_alive(int(held.get("pid", 0))):
                    self.path.unlink(missing_ok=True)  # its holder died: take it over
                    continue
                self.holder = held
                return False
            with os.fdopen(fd, "w") as f:
                json.dump(mine, f)
            return True
        return False

    def held_by_another(self) -> bool:
        """Whether a live process other than this one holds the lock."""
        try:
            held = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return False
        if held.get("host") != socket.gethostname():
            return True
        pid = int(held.get("pid", 0))
        return pid != os.getpid() and process_alive(pid)

    def release(self) -> None:
        self.path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):  # the folder goes with its last file
            self.path.parent.rmdir()


def batch_record(folder: str | Path, identities: Sequence[str]) -> Path:
    """Where an interrupted batch of these runs (their :attr:`~lifelong.scheduler.TrainJob.identity`) records
    what it had finished."""
    digest = hashlib.sha256("\n".join(identities).encode()).hexdigest()[:16]
    return Path(folder) / f"batch-{digest}.json"


def read_finished(path: Path) -> dict[str, int]:
    """Run identity -> the skill it stored, as an interrupted run of the same batch recorded it."""
    try:
        data = json.loads(path.read_text())
        return {str(k): int(v) for k, v in data["finished"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def write_finished(path: Path, finished: dict[str, int]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    partial.write_text(json.dumps({"finished": finished}))
    os.replace(partial, path)


def forget(path: Path) -> None:
    path.unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        path.parent.rmdir()
