"""Plugins the CLI finds, and the rewards it refuses: a missing plugin, one that raises on import, and a reward
defined in a script."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXE = str(Path(sys.executable).with_name("lifelong"))


def lifelong(tmp_path, *args, **env):
    return subprocess.run([EXE, "--db", str(tmp_path / "kb.db"), *args], cwd=tmp_path, capture_output=True,
                          text=True, env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tmp_path), **env})


@pytest.mark.parametrize("plugin,needle", [
    ("no_such_plugin", "plugin 'no_such_plugin' not found"),
    ("broken", "plugin 'broken' raised ZeroDivisionError at"),
    ("imports_missing", "plugin 'imports_missing' raised ModuleNotFoundError"),
    ("syntax", "plugin 'syntax' raised SyntaxError at {tmp}/syntax.py:2: invalid syntax"),
    ("clashing_sensor", "feature 'gL' is already provided by sensor 'ground'"),
])
def test_a_bad_plugin_is_a_one_line_error(tmp_path, plugin, needle):
    (tmp_path / "broken.py").write_text("x = 1 / 0\n")
    (tmp_path / "imports_missing.py").write_text("import not_installed_anywhere\n")
    (tmp_path / "syntax.py").write_text("import numpy\ndef broken(:\n    pass\n")
    needle = needle.format(tmp=tmp_path)
    (tmp_path / "clashing_sensor.py").write_text("import numpy as np\nimport lifelong\nlifelong.register_sensor("
                                                 "lifelong.Sensor('floor', (lifelong.Feature('gL', 0.5),), "
                                                 "lambda world: np.zeros((world.num_robots, 1))))\n")
    for r in (lifelong(tmp_path, "--plugin", plugin, "report"), lifelong(tmp_path, "report", LIFELONG_PLUGINS=plugin)):
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "kb.db").exists()  # nothing was opened


def test_a_reward_defined_in_a_script_is_refused_at_registration(tmp_path):
    script = tmp_path / "script.py"
    script.write_text("import numpy as np\nimport lifelong\n\n"
                      "def seek(readings):\n    return np.zeros(len(readings.forward))\n\n"
                      "lifelong.primitive('p9', seek, ['gL'], 'Training_Arena_3')\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert r.returncode != 0 and "defined in the script being run (__main__)" in r.stderr
    assert "move it into a module of its own" in r.stderr


RAISES_LATE = """import numpy as np
import lifelong

calls = 0


def flaky(readings):
    global calls
    calls += 1
    if calls > 100:  # after the probe at registration and some steps
        raise KeyError("no such reading")
    return np.zeros(len(readings.forward))


lifelong.register_reward(flaky)
"""


@pytest.fixture(scope="module")
def flaky_task(tmp_path_factory) -> Path:
    """A folder with the raising reward's plugin and a knowledge base holding its task q, made once."""
    base = tmp_path_factory.mktemp("flaky")
    (base / "flaky_rewards.py").write_text(RAISES_LATE)
    assert lifelong(base, "--plugin", "flaky_rewards", "add-task", "q", "--reward", "flaky_rewards:flaky",
                    "--features", "pR", "--arena", "Training_Arena_1").returncode == 0
    return base


@pytest.mark.slow
@pytest.mark.parametrize("command", [["train", "q", "--episodes", "2", "--steps", "2000", "--executor", "inline"],
                                     ["train", "q", "--episodes", "2", "--steps", "2000", "--executor", "process"],
                                     ["evaluate", "q", "--random", "--trials", "2"]])
def test_a_reward_that_raises_mid_run_is_a_runtime_failure_in_one_line(flaky_task, tmp_path, command):
    """User code raising while training or evaluating: exit 1, where it raised and what, nothing stored; the
    traceback only on request."""
    tmp_path = Path(shutil.copytree(flaky_task, tmp_path / "folder"))
    before = (tmp_path / "kb.db").read_bytes()
    r = lifelong(tmp_path, "--plugin", "flaky_rewards", *command)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"KeyError at {tmp_path / 'flaky_rewards.py'}:11: 'no such reading'" in " ".join(r.stderr.split())
    assert (tmp_path / "kb.db").read_bytes() == before
    r = lifelong(tmp_path, "--plugin", "flaky_rewards", *command, LIFELONG_TRACEBACK="1")
    assert r.returncode == 1 and "Traceback" in r.stderr and 'raise KeyError("no such reading")' in r.stderr


FLAKY_SENSOR = """\
import numpy as np
import lifelong

calls = []


def compute(world):
    calls.append(1)
    if len(calls) > 1:  # passes register_sensor's own probe, fails on the next world
        raise RuntimeError("the sensor broke")
    return np.zeros((world.num_robots, 1))


lifelong.register_sensor(lifelong.Sensor("flaky", (lifelong.Feature("fl", 0.5, 0.0, 1.0),), compute))
"""


def test_a_sensor_that_breaks_later_is_blamed_not_the_reward(tmp_path):
    """The library checks its built-in rewards on a world that runs every registered sensor: a sensor that
    fails there is named, with its file and line, and no built-in reward is blamed."""
    (tmp_path / "flaky_sensor.py").write_text(FLAKY_SENSOR)
    r = lifelong(tmp_path, "--plugin", "flaky_sensor", "train", "p1", "--episodes", "1", "--steps", "200")
    text = " ".join(r.stderr.split())
    assert r.returncode == 2 and "Traceback" not in text, r.stderr
    assert "a registered sensor failed on a world of 2 robots" in text
    assert f"RuntimeError at {tmp_path / 'flaky_sensor.py'}:10: the sensor broke" in text
    assert not (tmp_path / "kb.db").exists()
