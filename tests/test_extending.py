"""docs/extending.md, as written: its files are written into an empty folder, its commands run there in order,
then its Python block runs (twice: a second run reuses what the first stored)."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "extending.md").read_text()
EXE = Path(sys.executable).with_name("lifelong")


def files() -> dict[str, str]:
    found = re.findall(r"```(?:python|toml)\n# file: (\S+)\n(.*?)```", DOC, re.S)
    return {name: body for name, body in found}


def commands() -> list[str]:
    block = re.search(r"```bash\n(.*?)```", DOC, re.S)
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_tutorial_runs_as_written(tmp_path):
    for name, body in files().items():
        (tmp_path / name).write_text(body)
    assert {"my_sonar.py", "sonar_room.toml", "p7.toml", "C8.toml"} <= set(files())
    env = {k: v for k, v in os.environ.items() if k not in ("LIFELONG_DB", "LIFELONG_PLUGINS", "PYTHONPATH")}
    outputs = []
    for line in commands():
        if line.startswith("export "):
            key, value = line[len("export "):].split("=", 1)
            env[key] = value.replace("$PWD", str(tmp_path))
            continue
        args = shlex.split(line)
        assert args[0] == "lifelong", line
        r = subprocess.run([str(EXE), *args[1:]], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0 and "Traceback" not in r.stderr, f"{line}\n{r.stderr}"
        outputs.append(r.stdout + r.stderr)
    assert any("C8" in o and "Test_Arena_1" in o for o in outputs)
    python = [b for b in re.findall(r"```python\n(.*?)```", DOC, re.S) if not b.startswith("# file: ")]
    assert len(python) == 1
    (tmp_path / "tutorial.py").write_text(python[0])
    for _ in range(2):
        r = subprocess.run([sys.executable, "tutorial.py"], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "C8 composed:" in r.stdout


def test_without_the_plugin_the_tutorials_tasks_name_the_flag(tmp_path):
    for name, body in files().items():
        (tmp_path / name).write_text(body)
    env = {k: v for k, v in os.environ.items() if k not in ("LIFELONG_DB", "LIFELONG_PLUGINS")}
    env["PYTHONPATH"] = str(tmp_path)
    r = subprocess.run([str(EXE), "add-task", "p7", "--from-file", "p7.toml"], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--plugin my_sonar" in r.stderr and "unknown feature(s) echo" in r.stderr


def test_a_robot_of_your_own_runs_as_written(tmp_path):
    """The "A robot of your own" section: its files, then its ``sh`` block's commands in order."""
    for name, body in files().items():
        (tmp_path / name).write_text(body)
    assert {"my_rover.toml", "rover_room.toml", "my_rover.py", "r1.toml"} <= set(files())
    env = {k: v for k, v in os.environ.items() if k not in ("LIFELONG_DB", "LIFELONG_PLUGINS", "PYTHONPATH")}
    block = re.search(r"```sh\n(.*?)```", DOC, re.S)
    outputs = []
    for line in (x for x in block.group(1).splitlines() if x.strip()):
        if line.startswith("export "):
            key, value = line[len("export "):].split("=", 1)
            env[key] = value.replace("$PWD", str(tmp_path))
            continue
        args = shlex.split(line)
        r = subprocess.run([str(EXE), *args[1:]], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0 and "Traceback" not in r.stderr, f"{line}\n{r.stderr}"
        outputs.append(r.stdout + r.stderr)
    assert any("Rover_Room" in o and "my-rover" in o for o in outputs), outputs[-1]
