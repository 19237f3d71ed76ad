"""What a user copies runs, and runs again: CI runs every example and the docs' Python snippets twice on one
database (the second run must reuse what the first stored, not fail on it)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[1]


def test_new_primitive_example_runs_twice(tmp_path):
    for _ in range(2):
        r = subprocess.run([sys.executable, str(ROOT / "examples" / "new_primitive.py"), "--db",
                            str(tmp_path / "e.db"), "--steps", "512"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "C5" in r.stdout and "composed" in r.stdout


def blocks() -> list[str]:
    """The Python blocks of docs/api.md, shrunk to a tiny budget."""
    text = (ROOT / "docs" / "api.md").read_text()
    found = re.findall(r"```python\n(.*?)```", text, re.S)
    return [b.replace("Budget(20, 5000)", "Budget(1, 256)").replace("trials=10", "trials=2") for b in found]


FILES = {re.match(r"# file: (\S+)", b).group(1): b for b in blocks() if b.startswith("# file: ")}
"""Blocks that are modules (``# file: NAME``): written beside the snippets, which import them."""
SNIPPETS = [b for b in blocks() if not b.startswith("# file: ")]


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_api_snippets_run_twice(tmp_path, index):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    script = tmp_path / "snippet.py"
    script.write_text(SNIPPETS[index])
    for _ in range(2):
        r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr


def test_the_gymnasium_snippet_scores_a_reward_that_varies(tmp_path):
    snippet = next(s for s in SNIPPETS if 'gym.make("lifelong/Test_Arena_4-v0"' in s)
    (tmp_path / "world.py").write_text(snippet)
    r = subprocess.run([sys.executable, "world.py"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    low, high = (float(x) for x in re.findall(r"min (-?[0-9.]+), max (-?[0-9.]+)", r.stdout)[0])
    assert low < high, r.stdout


def test_the_cli_uses_the_snippets_reward_through_a_plugin(tmp_path):
    """After the snippet stored p4, a fresh CLI process trains it with --plugin (and LIFELONG_PLUGINS); without,
    it refuses with exit 2 and names the flag."""
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "snippet.py").write_text(SNIPPETS[0])
    stored = subprocess.run([sys.executable, "snippet.py"], cwd=tmp_path, capture_output=True)
    assert stored.returncode == 0
    exe = str(Path(sys.executable).with_name("lifelong"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    env.pop("LIFELONG_PLUGINS", None)
    args = ["train", "p4", "--episodes", "1", "--steps", "64", "--executor", "inline"]
    bare = subprocess.run([exe, *args], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert bare.returncode == 2 and "--plugin my_rewards" in " ".join(bare.stderr.split())
    flag = subprocess.run([exe, "--plugin", "my_rewards", *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True)
    assert flag.returncode == 0, flag.stderr
    variable = subprocess.run([exe, *args], cwd=tmp_path, env={**env, "LIFELONG_PLUGINS": "my_rewards"},
                              capture_output=True, text=True)
    assert variable.returncode == 0, variable.stderr
