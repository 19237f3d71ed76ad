"""A checkpoint's identity and its owner: a run resumes only its own checkpoint, held by one coordinator."""

import json
import subprocess
import sys
from dataclasses import replace

from lifelong import A2CConfig, Budget
from lifelong.rooms.checkpoints import Lock, batch_record, read_finished, write_finished
from lifelong.rooms.scheduler import TrainJob
from lifelong.tasks import builtin_tasks


def job(**change) -> TrainJob:
    base = TrainJob(builtin_tasks()["p1"], 1, Budget(2, 64), 0)
    return replace(base, **change)


def test_every_setting_that_changes_a_run_changes_its_identity():
    from lifelong.arenas import arena_to_dict, load_arena

    p1 = builtin_tasks()["p1"]
    elsewhere = p1.model_copy(update={"scaffold_arena": arena_to_dict(load_arena("Test_Arena_1"))})
    variants = [job(), job(seed=1), job(budget=Budget(3, 64)), job(representation=2), job(scaffolded=False),
                job(config=A2CConfig(learning_rate=0.005)), job(task=elsewhere),
                job(init=({"w": [[1.0]]}, {"w": [[0.0]]})), job(init=({"w": [[2.0]]}, {"w": [[0.0]]}))]
    identities = [v.identity for v in variants]
    assert len(set(identities)) == len(identities)
    assert job().identity == job().identity  # and only those: the same settings, the same identity


def test_a_checkpoint_has_one_coordinator_and_a_dead_ones_lock_is_taken_over(tmp_path):
    folder = tmp_path / "kb.db.checkpoints"
    first, second = Lock(folder / "run.safetensors"), Lock(folder / "run.safetensors")
    assert first.acquire() and second.acquire()  # one process holds it once, whoever asks
    assert not first.held_by_another()
    first.release()
    import socket

    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        folder.mkdir(exist_ok=True)
        first.path.write_text(json.dumps({"pid": other.pid, "host": socket.gethostname()}))
        assert not second.acquire() and second.holder["pid"] == other.pid and second.held_by_another()
    finally:
        other.kill()
        other.wait()
    assert second.acquire()  # its holder is gone
    second.release()
    assert not folder.exists()  # the folder goes with its last file
    folder.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    import socket

    first.path.write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname()}))
    assert Lock(folder / "run.safetensors").acquire()  # its holder is gone
    other_host = Lock(folder / "b.safetensors")
    other_host.path.write_text(json.dumps({"pid": 1, "host": "elsewhere"}))
    assert not Lock(folder / "b.safetensors").acquire()  # a holder on another host may be alive


def test_a_lock_is_taken_when_another_release_removes_its_folder_in_between(tmp_path, monkeypatch):
    """Coordinators share the leases folder, and a release removes it with its last lock: between this one's
    mkdir and its create, the folder can be gone (a clean CI run failed so). The lock is taken all the same."""
    import os

    from lifelong.rooms import checkpoints

    real_open, raced = os.open, []

    def open_after_a_release(path, *args):
        if not raced:  # the other coordinator's release runs here, once
            raced.append(path)
            os.rmdir(os.path.dirname(path))
        return real_open(path, *args)

    monkeypatch.setattr(checkpoints.os, "open", open_after_a_release)
    lock = Lock(tmp_path / "leases" / "run")
    assert lock.acquire() and raced and lock.path.exists()
    assert json.loads(lock.path.read_text())["pid"] == os.getpid()


def test_a_batch_records_what_it_finished(tmp_path):
    record = batch_record(tmp_path / "ck", ["a", "b"])
    assert record != batch_record(tmp_path / "ck", ["a", "c"]) and read_finished(record) == {}
    write_finished(record, {"a": 7})
    assert read_finished(record) == {"a": 7}
    record.write_text("not json")
    assert read_finished(record) == {}


def test_the_stop_flag_stops_an_inline_run_at_its_next_update_with_a_checkpoint(tmp_path):
    """What the CLI's signal handlers set beside the KeyboardInterrupt they raise, for when Python swallows it."""
    import pytest

    from lifelong import Interrupted, Library
    from lifelong.rooms.stop import STOP_REQUESTED

    lib = Library(str(tmp_path / "kb.db"))
    try:
        with pytest.raises(Interrupted, match="0 finished runs stored, 1 checkpoint left"):
            lib.train("p3", budget=Budget(3, 512), trials=2, executor="inline", checkpoint_dir=tmp_path / "ck",
                      on_episode=lambda *_: STOP_REQUESTED.set())
    finally:
        STOP_REQUESTED.clear()
    assert len(list((tmp_path / "ck").glob("*.safetensors"))) == 1  # the second run never started
    assert not [k for t in lib.report() for k in t.skills]  # nothing half-trained was stored


def test_ctrl_c_during_inline_training_raises_nothing_mid_update_and_still_stops(tmp_path):
    """A KeyboardInterrupt raised at an arbitrary point can leave a lock held (a rich progress bar's) and hang
    the exit; while A2C's learn runs inline the CLI's handler only sets the flag, which learn checks at every
    update. Outside training it raises, as before."""
    import signal

    import pytest
    from lifelong.cli.main import _interrupt

    from lifelong import Interrupted, Library
    from lifelong.rooms.stop import STOP_REQUESTED, STOPS_ITSELF

    raised = []

    def ctrl_c(*_):
        assert STOPS_ITSELF.is_set()  # inside learn
        try:
            _interrupt(signal.SIGINT, None)
        except KeyboardInterrupt:
            raised.append(True)

    lib = Library(str(tmp_path / "kb.db"))
    try:
        with pytest.raises(Interrupted, match="1 checkpoint left"):
            lib.train("p3", budget=Budget(3, 512), trials=1, executor="inline", checkpoint_dir=tmp_path / "ck",
                      on_episode=ctrl_c)
        assert not raised and STOP_REQUESTED.is_set() and not STOPS_ITSELF.is_set()
        STOP_REQUESTED.clear()
        with pytest.raises(KeyboardInterrupt):  # not training: the handler interrupts at once
            _interrupt(signal.SIGINT, None)
    finally:
        STOP_REQUESTED.clear()


SECOND_CTRL_C_INSIDE_THE_FIRST = """
import signal, sys
from lifelong.cli.main import _interrupt
from lifelong.rooms.stop import STOP_REQUESTED, STOPS_ITSELF

signal.signal(signal.SIGINT, _interrupt)
STOPS_ITSELF.set()  # inline training: the handler only sets the flag


def second_ctrl_c_at(k):
    # the second handler runs, nested, at the k-th line the first one runs (its own, the flag's)
    lines, fired, active = [0], [], [False]

    def inside(frame, event, arg):
        if event == "line":
            lines[0] += 1
            if lines[0] == k:
                fired.append(True)
                signal.raise_signal(signal.SIGINT)  # untraced: this runs inside the trace function
        return inside

    def calls(frame, event, arg):
        active[0] = active[0] or frame.f_code is _interrupt.__code__
        return inside if active[0] else None

    STOP_REQUESTED.clear()
    sys.settrace(calls)
    signal.raise_signal(signal.SIGINT)
    sys.settrace(None)
    assert STOP_REQUESTED.is_set()
    return bool(fired)


k = 1
while second_ctrl_c_at(k):
    k += 1
print(k - 1)
"""


def test_a_second_ctrl_c_whose_handler_interrupts_the_first_ones_does_not_deadlock():
    """Two Ctrl-Cs at once: Python may run the second handler between any two lines of the first. With a
    threading.Event for the flag, the first held the Event's lock inside ``set`` and the second waited on it
    forever (``lifelong train`` hung on a double Ctrl-C). At every line of the first handler, the second runs
    and returns, and exactly one of the two is the first (the other says it is still stopping)."""
    import subprocess
    import sys

    try:
        r = subprocess.run([sys.executable, "-c", SECOND_CTRL_C_INSIDE_THE_FIRST], capture_output=True, text=True,
                           timeout=30)
    except subprocess.TimeoutExpired:
        raise AssertionError("the second handler deadlocked inside the first") from None
    assert r.returncode == 0, r.stderr
    points = int(r.stdout)
    assert points >= 3  # the handler's own lines and the flag's
    assert r.stderr.count("still stopping") == points, r.stderr
