"""A run's lease always ends: its holder is known by pid, host and process start (a pid the system gave to
another process is not the holder), it expires without a heartbeat on SQLite as on PostgreSQL, a coordinator
that waits says so once, and ``--no-wait`` gives up at once."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest
from lifelong.skills_db.models import LeaseRow

from lifelong import Budget, Library, LifelongError
from lifelong.agents.learners import robot_defaults
from tests.helpers import invoke


def _key(lib: Library) -> str:
    """The lease key of ``train p1 --episodes 1 --steps 64`` (seed 0, the e-puck's defaults)."""
    job = lib.trainer._jobs("p1", 1, Budget(1, 64), 0, True, robot_defaults("e-puck"), 1, None, False)[0]
    return job.lease_key


def _plant(lib: Library, key: str, pid: int, host: str, started: int | None, renewed: float) -> None:
    """A lease as another coordinator left it."""
    if lib.store.lease_dir is not None:
        lib.store.lease_dir.mkdir(parents=True, exist_ok=True)
        (lib.store.lease_dir / f"{key}.lock").write_text(json.dumps(
            {"pid": pid, "host": host, "started": started, "taken": renewed, "renewed": renewed}))
        return
    with lib.store.write() as s:
        s.add(LeaseRow(key=key, host=host, pid=pid, started=started, taken_at=renewed, renewed_at=renewed))


@pytest.fixture
def live_process():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield proc.pid
    proc.kill()
    proc.wait()


def test_a_lease_whose_pid_now_belongs_to_another_process_is_taken_over(database_url, live_process):
    lib = Library(database_url)
    key = _key(lib)
    _plant(lib, key, live_process, socket.gethostname(), 12345, time.time())  # alive, but started at another time
    assert lib.store.lease_holder(key) is None and lib.store.take_lease(key)
    lib.store.release_leases([key])
    from lifelong.rooms.checkpoints import process_started

    _plant(lib, key, live_process, socket.gethostname(), process_started(live_process), time.time())
    holder = lib.store.lease_holder(key)  # the same process, started when it says: the holder
    assert holder is not None and holder.pid == live_process and not lib.store.take_lease(key)
    lib.close()


def test_a_lease_from_another_host_expires_without_a_heartbeat(database_url):
    from lifelong.rooms.store import LEASE_TTL

    lib = Library(database_url)
    key = _key(lib)
    _plant(lib, key, 1, "elsewhere", None, time.time() - 2 * LEASE_TTL)
    assert lib.store.lease_holder(key) is None and lib.store.take_lease(key)
    lib.store.renew_leases([key])  # this holder's heartbeat keeps it
    lib.close()


def test_a_coordinator_says_once_whom_it_waits_for_and_no_wait_gives_up_at_once(database_url, monkeypatch):
    from lifelong.rooms import store, training

    lib = Library(database_url)
    key = _key(lib)
    _plant(lib, key, 4242, "elsewhere", None, time.time())
    args = ("train", "p1", "--episodes", "1", "--steps", "64", "--executor", "inline")
    r = invoke(database_url, *args, "--no-wait")
    assert r.exit_code == 1 and "p1 seed 0 is being trained by elsewhere:4242" in r.output, r.output
    assert lib.store.skill_count() == 0
    monkeypatch.setattr(store, "LEASE_TTL", 1.0)  # the other host never renews: its lease ends in a second
    monkeypatch.setattr(training, "LEASE_POLL_S", 0.05)
    start = time.monotonic()
    r = invoke(database_url, *args)
    assert r.exit_code == 0 and r.output.count("waiting for elsewhere:4242") == 1, r.output
    assert lib.store.skill_count() == 1 and time.monotonic() - start < 30
    lib.close()


def test_the_python_api_gives_up_at_once_too(tmp_path):
    lib = Library(str(tmp_path / "kb.db"))
    _plant(lib, _key(lib), 4242, "elsewhere", None, time.time())
    lib.trainer.wait = False
    with pytest.raises(LifelongError, match="is being trained by elsewhere:4242"):
        lib.train("p1", budget=Budget(1, 64), config=robot_defaults("e-puck"), executor="inline")
    lib.close()
