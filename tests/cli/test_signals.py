"""Every run of `lifelong train` checkpoints and resumes like a single run, whichever signal stops it: Ctrl-C at
the terminal (SIGINT to the process group), SIGINT or SIGTERM to the coordinator alone (what `kill` and job
schedulers send), SIGTERM to the group."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lifelong import Library

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[2]
TRAIN = ["train", "p1", "--episodes", "200", "--steps", "5000", "--trials", "2"]


def lifelong(db: Path, *args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "from lifelong.cli.main import app; app()", "--db", str(db), *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **popen)


def started(logs: Path, runs: int) -> bool:
    return len(list(logs.glob("*/updates.csv"))) >= runs


@pytest.mark.parametrize("executor", ["process", "inline"])
@pytest.mark.parametrize("sig,group", [(signal.SIGINT, True), (signal.SIGINT, False), (signal.SIGTERM, False),
                                       (signal.SIGTERM, True)], ids=["ctrl-c", "kill-int", "kill-term", "term-group"])
def test_every_run_checkpoints_and_resumes(tmp_path, sig, group, executor):
    if executor == "inline" and group:
        pytest.skip("one process: the group and the coordinator are the same")
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    args = [*TRAIN, "--executor", executor, "--log-dir", str(logs)]
    proc = lifelong(db, *args)
    while not started(logs, 2 if executor == "process" else 1):  # progress, however slow the machine
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    time.sleep(0.5)
    (os.killpg if group else os.kill)(proc.pid, sig)
    out, err = proc.communicate()
    assert proc.returncode == (143 if sig == signal.SIGTERM else 130), err
    assert "resume with" in err and "Traceback" not in err
    checkpoints = sorted((tmp_path / "kb.db.checkpoints").glob("*.safetensors"))
    expected = 2 if executor == "process" else 1  # inline: the second run had not started
    assert len(checkpoints) == expected, err
    assert f"{expected} checkpoint" in err  # the message names the checkpoints that exist, and how many
    printed = err.split("resume with:")[1].split()
    assert printed[0] == "lifelong" and "--reuse" in printed  # the finished runs are returned, not retrained
    resumed = lifelong(db, *printed[3:])  # the printed command, less "lifelong --db DB"
    out, err = resumed.communicate()
    assert resumed.returncode == 0, err
    skills = json.loads(out)["skills"]
    assert len(skills) == 2 and not list((tmp_path / "kb.db.checkpoints").glob("*.safetensors"))
    lib = Library(str(db))
    assert all(len(lib.training_curve(k)) == 200 for k in skills)
