"""Who may use a checkpoint (or, for a SQLite knowledge base, train a run), and what an interrupted batch
had finished.

- A checkpoint belongs to one coordinator at a time: ``<checkpoint>.lock`` holds its pid and host. A second
  coordinator of the same run on the same knowledge base neither resumes it nor deletes it (the run's lease in
  the knowledge base makes it wait for the first's result: :meth:`lifelong.rooms.training.Trainer.run`). A lock whose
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
import time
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


def process_started(pid: int) -> int | None:
    """When process ``pid`` started, in clock ticks since boot (Linux's ``/proc/PID/stat``); None where that
    cannot be read. A pid that the system gave to a new process after its holder died has another start."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat[stat.rindex(")") + 2:].split()[19])  # field 22: after the command name, which may hold spaces
    except (OSError, ValueError, IndexError):
        return None


def holder_alive(pid: int, started: int | None) -> bool:
    """Whether the process that took a claim (``pid``, started at ``started``) still runs on this host: not a
    process that was given its pid since."""
    if not process_alive(pid):
        return False
    return started is None or process_started(pid) in (None, started)


def me() -> dict:
    """This process, as a claim names its holder."""
    return {"pid": os.getpid(), "host": socket.gethostname(), "started": process_started(os.getpid())}


RETRIES = 100
"""Tries a :meth:`Lock.acquire` makes: a dead holder's lock is taken over on the next, and a folder that another
coordinator's release removed between making it and creating the lock file is made again."""


class Lock:
    """The claim of one coordinator on one checkpoint (``<checkpoint>.lock``), or on a run (a SQLite knowledge
    base's lease): its holder's pid, host and process start time, and with a ``ttl``, when it was last renewed;
    one not renewed for ``ttl`` seconds has expired, whoever holds it."""

    def __init__(self, checkpoint: str | Path, ttl: float | None = None) -> None:
        self.path = Path(f"{checkpoint}.lock")
        self.ttl = ttl
        self.holder: dict | None = None
        """Who holds it, where the claim failed."""

    def _mine(self) -> dict:
        now = time.time()
        return me() | {"taken": now} | ({"renewed": now} if self.ttl is not None else {})

    @staticmethod
    def _same(held: dict, mine: dict) -> bool:
        return all(held.get(k) == mine[k] for k in ("pid", "host", "started"))

    def _ended(self, held: dict) -> bool:
        """Whether a claim no longer holds: expired, or its holder's process gone from this host."""
        if self.ttl is not None and time.time() - float(held.get("renewed", 0)) > self.ttl:
            return True
        return held.get("host") == socket.gethostname() and not holder_alive(int(held.get("pid", 0)),
                                                                            held.get("started"))

    def acquire(self) -> bool:
        """Take the lock; False (``holder`` set) where another live coordinator holds it."""
        mine = self._mine()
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
                if self._same(held, mine):  # this process holds it already (another job of one batch): still ours
                    return True
                if self._ended(held):
                    self.path.unlink(missing_ok=True)  # expired, or its holder died: take it over
                    continue
                self.holder = held
                return False
            with os.fdopen(fd, "w") as f:
                json.dump(mine, f)
            return True
        return False

    def held(self) -> dict | None:
        """Who holds the lock now, if anyone does (a claim that has ended holds nothing)."""
        try:
            held = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None
        return None if not isinstance(held, dict) or self._ended(held) else held

    def held_by_another(self) -> bool:
        """Whether a live process other than this one holds the lock."""
        held = self.held()
        return held is not None and not self._same(held, me())

    def renew(self) -> None:
        """Say that this holder is still at it (a lease's heartbeat): the claim's renewal time, rewritten whole."""
        held = self.held()
        if held is None or not self._same(held, me()):
            return
        partial = self.path.with_name(f".{self.path.name}.{os.getpid()}")
        partial.write_text(json.dumps(self._mine() | {"taken": held.get("taken")}))
        os.replace(partial, self.path)

    def release(self) -> None:
        self.path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):  # the folder goes with its last file
            self.path.parent.rmdir()


def batch_record(folder: str | Path, identities: Sequence[str]) -> Path:
    """Where an interrupted batch of these runs (their :attr:`~lifelong.rooms.scheduler.TrainJob.identity`) records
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
