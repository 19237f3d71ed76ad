"""The README's "Using it" block, run literally, line by line, in an empty folder, as a newcomer would."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[1]


def using_it() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Using it\n\n```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no 'Using it' bash block"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_readme_block_runs_as_written(tmp_path):
    """With docs/api.md's plugin module, my_rewards.py, in the folder and on PYTHONPATH, as the block says; the
    block needs no file of the clone's (the stream is the package's own)."""
    api = (ROOT / "docs" / "api.md").read_text()
    (tmp_path / "my_rewards.py").write_text(re.search(r"```python\n(# file: my_rewards.py\n.*?)```", api, re.S)[1])
    exe = Path(sys.executable).with_name("lifelong")
    env = {k: v for k, v in os.environ.items() if k not in ("LIFELONG_DB", "LIFELONG_PLUGINS")}
    env["PYTHONPATH"] = str(tmp_path)
    for line in using_it():
        args = shlex.split(line, comments=True)
        assert args[0] == "lifelong", line
        r = subprocess.run([str(exe), *args[1:]], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0, f"{line}\n{r.stderr}"
        assert "Traceback" not in r.stderr, line
    assert (tmp_path / "skills.db").exists() and (tmp_path / "out" / "experiments.db").exists()
