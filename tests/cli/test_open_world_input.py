"""Bad input of the open world, through the CLI: each is exit 2, one clear line, and the database unchanged."""

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

EXE = str(Path(sys.executable).with_name("lifelong"))

PLUGIN = '''
import numpy as np
import lifelong


def nan_after_a_while(readings):
    return np.where(readings.facts.steps > 10, np.nan, 0.0)


class FlatMemory(lifelong.StatefulReward):
    def reset(self, mask):
        self.total = np.zeros(1)

    def __call__(self, readings):
        return np.zeros(len(readings.state))


lifelong.register_reward(nan_after_a_while)
'''

FLAT = PLUGIN.replace("lifelong.register_reward(nan_after_a_while)", "lifelong.register_reward(FlatMemory)")


def run(tmp_path, *args, plugin="userplug"):
    return subprocess.run([EXE, "--db", str(tmp_path / "kb.db"), "--plugin", plugin, *args], cwd=tmp_path,
                          capture_output=True, text=True, env={"PATH": "/usr/bin:/bin",
                                                                             "PYTHONPATH": str(tmp_path)})


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def prepared(tmp_path_factory) -> Path:
    """The plugins and a knowledge base holding task pn, made once (a CLI start is seconds)."""
    base = tmp_path_factory.mktemp("open-world")
    (base / "userplug.py").write_text(PLUGIN)
    (base / "flatplug.py").write_text(FLAT)
    r = run(base, "add-task", "pn", "--reward", "userplug:nan_after_a_while", "--features", "gL",
            "--arena", "Training_Arena_3")
    assert r.returncode == 0, r.stderr
    return base


@pytest.fixture
def folder(prepared, tmp_path) -> Path:
    """A test's own copy of ``prepared``."""
    return Path(shutil.copytree(prepared, tmp_path / "folder"))


def test_a_reward_turning_nan_during_evaluation(folder):
    before = digest(folder / "kb.db")
    r = run(folder, "evaluate", "pn", "--random", "--trials", "1", "--episodes", "1", "--steps", "50")
    assert r.returncode == 2 and "NaN or inf during evaluation" in r.stderr and "Traceback" not in r.stderr
    assert digest(folder / "kb.db") == before


def test_a_reward_turning_nan_during_training_is_a_runtime_failure_that_stores_nothing(folder):
    before = digest(folder / "kb.db")
    r = run(folder, "train", "pn", "--episodes", "1", "--steps", "500", "--executor", "inline")
    assert r.returncode == 1 and "NaN or inf" in r.stderr and "Traceback" not in r.stderr
    assert digest(folder / "kb.db") == before


@pytest.mark.parametrize("args,needle", [
    (["add-task", "pf", "--reward", "flatplug:FlatMemory", "--features", "gL", "--arena", "Training_Arena_3"],
     "state 'total' has shape (1,)"),
    (["add-task", "px", "--reward", "userplug:nan_after_a_while", "--features", "odom", "--arena",
      "Training_Arena_3"], "unknown feature(s) odom: no registered sensor provides them"),
    (["add-task", "pl", "--reward", "userplug:nan_after_a_while", "--features", "lF", "--arena", "lit.toml"],
     "lit.toml: lights[0] at (3.0, 1.0) lies outside the 2.0 x 2.0 m walls"),
    (["add-task", "po", "--reward", "userplug:nan_after_a_while", "--features", "gL", "--arena", "blocked.toml"],
     "blocked.toml: lights[0] at (1.0, 1.0) overlaps obstacles[0]"),
])
def test_refused_definitions(folder, args, needle):
    (folder / "lit.toml").write_text('name = "lit"\n[[lights]]\ncenter = [3.0, 1.0]\n')
    (folder / "blocked.toml").write_text('name = "b"\n[[obstacles]]\nkind = "circle"\ncenter = [1, 1]\nradius = 0.1\n'
                                         '[[lights]]\ncenter = [1.0, 1.0]\n')
    before = digest(folder / "kb.db")
    plugin = "flatplug" if "flatplug:FlatMemory" in args else "userplug"
    r = run(folder, *args, plugin=plugin)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert digest(folder / "kb.db") == before
