"""Every run of `lifelong train` checkpoints and resumes like a single run, whichever signal stops it: Ctrl-C at
the terminal (SIGINT to the process group), SIGINT or SIGTERM to the coordinator alone (what `kill` and job
schedulers send), SIGTERM to the group."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lifelong import Library

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[2]
EPISODES = 100
"""Each run trains 100 x 5,000 steps, about 2 s on an idle core: long enough for a signal to land mid-run
however fast the machine, and the resumed command trains the rest of both runs."""
TRAIN = ["train", "p1", "--episodes", str(EPISODES), "--steps", "5000", "--trials", "2"]


def lifelong(db: Path, *args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "from lifelong.cli.main import app; app()", "--db", str(db), *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **popen)


def finished(proc: subprocess.Popen, timeout: float = 300) -> tuple[str, str]:
    """The process's output once it exits; a process that hangs fails the test (killed, its stderr shown)
    instead of holding the suite until CI's limit."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f"still running after {timeout:.0f} s: {err[-2000:]}") from None


def started(logs: Path, runs: int) -> bool:
    return len(list(logs.glob("*/updates.csv"))) >= runs


def running(db: Path, logs: Path, args: list[str], runs: int) -> subprocess.Popen:
    """``lifelong --db DB ARGS`` (logging to ``logs``) once ``runs`` of its runs are training, however slow the
    machine, and half a second more."""
    proc = lifelong(db, *args)
    while not started(logs, runs):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    time.sleep(0.5)
    return proc


@pytest.mark.parametrize("executor", ["process", "inline"])
@pytest.mark.parametrize("sig,group", [(signal.SIGINT, True), (signal.SIGINT, False), (signal.SIGTERM, False),
                                       (signal.SIGTERM, True)], ids=["ctrl-c", "kill-int", "kill-term", "term-group"])
def test_every_run_checkpoints_and_resumes(tmp_path, sig, group, executor):
    if executor == "inline" and group:
        pytest.skip("one process: the group and the coordinator are the same")
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = [*TRAIN, "--executor", executor, "--log-dir", str(logs)]
    proc = running(db, logs, args, 2 if executor == "process" else 1)
    (os.killpg if group else os.kill)(proc.pid, sig)
    out, err = finished(proc)
    assert proc.returncode == (143 if sig == signal.SIGTERM else 130), err
    assert "resume with" in err and "Traceback" not in err
    checkpoints = sorted((tmp_path / "kb.db.checkpoints").glob("*.safetensors"))
    expected = 2 if executor == "process" else 1  # inline: the second run had not started
    assert len(checkpoints) == expected, err
    assert f"{expected} checkpoint" in err  # the message names the checkpoints that exist, and how many
    assert f"resume with the same command, in {ROOT}:" in err  # the folder a relative --db is relative to
    printed = err.split(f"in {ROOT}:")[1].split()
    assert printed[0] == "lifelong" and printed[3:] == args  # the same command resumes, no --reuse needed
    resumed = lifelong(db, *printed[3:])  # the printed command, less "lifelong --db DB"
    out, err = finished(resumed)
    assert resumed.returncode == 0, err
    skills = json.loads(out)["skills"]
    assert len(skills) == 2 and not (tmp_path / "kb.db.checkpoints").exists()  # no lock, record or folder left
    lib = Library(str(db))
    assert all(len(lib.training_curve(k)) == EPISODES for k in skills)


@pytest.mark.parametrize("gap", [0.0, 0.02, 0.2])
def test_a_double_ctrl_c_stops_once_with_a_true_message_and_no_traceback(tmp_path, gap):
    """The second SIGINT lands while the first writes its checkpoint, or while Python exits: it is not a
    second exception (before, it named a checkpoint that was never written, or printed "Exception ignored in
    atexit callback" with a traceback)."""
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = [*TRAIN, "--executor", "inline", "--log-dir", str(logs)]
    proc = running(db, logs, args, 1)
    os.kill(proc.pid, signal.SIGINT)
    time.sleep(gap)
    os.kill(proc.pid, signal.SIGINT)
    _, err = finished(proc)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    checkpoints = sorted((tmp_path / "kb.db.checkpoints").glob("*.safetensors"))
    assert len(checkpoints) == 1 and "1 checkpoint" in err, err
    resumed = lifelong(db, *args)
    _, err = finished(resumed)
    assert resumed.returncode == 0, err


def test_a_ray_run_stopped_says_it_leaves_no_checkpoint_and_the_same_command_finishes_it(tmp_path):
    """Ray's workers are not this command's processes, so nothing tells them to checkpoint: the message says so
    (before, it named the checkpoint folder, which stayed empty), and the rerun trains the run from the start."""
    pytest.importorskip("ray", reason="the 'ray' extra is not installed")
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = ["train", "p1", "--episodes", "200", "--steps", "5000", "--executor", "ray", "--workers", "1",
            "--log-dir", str(logs)]
    proc = lifelong(db, *args, env=os.environ | {"RAY_USAGE_STATS_ENABLED": "0"})
    deadline = time.monotonic() + 180
    while not started(logs, 1) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGINT)
    _, err = finished(proc, 120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "runs on Ray do not checkpoint" in err and "checkpoint in" not in err, err
    assert not (tmp_path / "kb.db.checkpoints").exists()


def children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (Linux /proc)."""
    try:
        found = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []
    return [int(c) for c in found]


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_pool_workers_die_with_their_coordinator_on_kill_9(tmp_path):
    """kill -9 leaves the coordinator no chance to clean up: its workers must go by themselves (before, they ran
    on for 30 s, then hung for minutes holding their memory)."""
    proc = lifelong(tmp_path / "kb.db", *TRAIN, "--executor", "process", "--log-dir", str(tmp_path / "logs"))
    deadline = time.monotonic() + 120
    while not started(tmp_path / "logs", 2) and time.monotonic() < deadline:
        time.sleep(0.2)
    workers = children(proc.pid)
    assert len(workers) >= 2, proc.stderr.read() if proc.poll() is not None else workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 10
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers), [w for w in workers if alive(w)]


def test_a_pool_worker_killed_fails_its_run_plainly_and_the_same_command_finishes_both(tmp_path):
    """kill -9 (or the out-of-memory killer) of one of two pool workers: the pool stops the other, which
    checkpoints; the command names the dead run and the checkpoint (it printed a raw BrokenProcessPool), exits
    1, and the same command trains the dead run again and resumes the other, ending with an uninterrupted
    run's skills."""
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = [*TRAIN, "--executor", "process", "--log-dir", str(logs)]
    proc = running(db, logs, args, 2)
    workers = children(proc.pid)
    assert len(workers) == 2, workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = finished(proc, 120)
    assert proc.returncode == 1 and "Traceback" not in err and "BrokenProcessPool" not in err, err
    assert "its worker process died" in err and "the same command resumes" in err, err
    assert len(list((tmp_path / "kb.db.checkpoints").glob("*.safetensors"))) == 1, err
    resumed = lifelong(db, *args)
    out, err = finished(resumed)
    assert resumed.returncode == 0, err
    skills = json.loads(out)["skills"]
    lib = Library(str(db))
    assert len(skills) == 2 and sorted(lib.store.task_skill_ids("p1", newest=100)) == sorted(skills)
    reference = lifelong(tmp_path / "ref.db", *TRAIN, "--executor", "process")
    out, err = finished(reference)
    assert reference.returncode == 0, err
    ref = Library(str(tmp_path / "ref.db"))
    assert [lib.skill_info(k).actor_sha256 for k in skills] == [
        ref.skill_info(k).actor_sha256 for k in json.loads(out)["skills"]]


def test_a_resume_from_another_folder_finds_the_checkpoint_beside_the_knowledge_base(tmp_path):
    """Checkpoints live beside the knowledge base, not in the working folder: the same command run from
    elsewhere, with the same --db, resumes (a relative --db there would name another knowledge base, which is
    why the message says where to run it)."""
    db, logs, elsewhere = tmp_path / "kb.db", tmp_path / "logs", tmp_path / "elsewhere"
    elsewhere.mkdir()
    args = ["train", "p1", "--episodes", str(EPISODES), "--steps", "5000", "--executor", "inline", "--log-dir",
            str(logs)]
    proc = running(db, logs, args, 1)
    os.kill(proc.pid, signal.SIGINT)
    _, err = finished(proc)
    assert proc.returncode == 130 and "1 checkpoint" in err, err
    resumed = subprocess.run([sys.executable, "-c", "from lifelong.cli.main import app; app()", "--db", str(db),
                              *args], cwd=elsewhere, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    (skill,) = json.loads(resumed.stdout)["skills"]
    assert len(Library(str(db)).training_curve(skill)) == EPISODES and not (tmp_path / "kb.db.checkpoints").exists()
    assert list(elsewhere.iterdir()) == []  # nothing made in the folder it ran from


def test_a_resume_after_some_runs_finished_ends_with_exactly_the_runs_asked_for(tmp_path):
    """Interrupted after the first of three inline runs finished: the same command, without --reuse, returns
    that run's skill and trains the other two, and every skill equals an uninterrupted run's."""
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = ["train", "p3", "--episodes", "20", "--steps", "10000", "--trials", "3", "--executor", "inline",
            "--log-dir", str(logs)]
    proc = lifelong(db, *args)
    while not started(logs, 2):  # inline: the second run starts once the first is stored
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    _, err = finished(proc)
    count = re.search(r"(\d) finished runs? stored", err)
    assert proc.returncode == 130 and count and 1 <= int(count[1]) <= 2, err
    resumed = lifelong(db, *args)
    out, err = finished(resumed)
    assert resumed.returncode == 0, err
    lib = Library(str(db))
    skills = json.loads(out)["skills"]
    stored = lib.store.task_skill_ids("p3", newest=100)
    assert len(skills) == 3 and sorted(stored) == sorted(skills)  # three asked, three stored: none twice
    reference = Library(str(tmp_path / "ref.db"))
    from lifelong import Budget

    again = reference.train("p3", budget=Budget(20, 10000), trials=3, executor="inline")
    assert [lib.skill_info(k).actor_sha256 for k in skills] == [reference.skill_info(k).actor_sha256 for k in again]


def test_kill_9_then_the_same_command_ends_with_exactly_the_runs_asked_for(tmp_path):
    """kill -9 runs no handler: the batch's record of its finished runs is written as each is stored, so the
    same command returns those and trains only the rest (it stored 6 skills for 4 asked)."""
    db = tmp_path / "kb.db"
    args = [*TRAIN[:-1], "3", "--executor", "inline"]
    proc = lifelong(db, *args)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if db.exists():
            with Library(str(db)) as lib:
                if lib.store.skill_count() >= 1:
                    break
        time.sleep(0.1)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    with Library(str(db)) as lib:
        first = lib.store.skill_count()
    assert 1 <= first < 3
    out, err = finished(lifelong(db, *args))
    assert json.loads(out)["skills"][:first] == list(range(1, first + 1)), err
    with Library(str(db)) as lib:
        assert lib.store.skill_count() == 3, err
    assert f"returned {first} already stored" in err
