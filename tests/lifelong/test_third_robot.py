"""A third robot is files, not edits: tests/data/khepera/ holds a Khepera-like robot file (five discrete
actions, a ring range sensor, two ground sensors, a light sensor), its arena, its profile, its stream and limit
files and a plugin module registering them; the library's commands run on it as they do on the e-puck."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = ROOT / "tests" / "data" / "khepera"


def lifelong(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = os.environ | {"PYTHONPATH": f"{HERE}{os.pathsep}{ROOT}", "LIFELONG_PLUGINS": "khepera_robot"}
    return subprocess.run([sys.executable, "-m", "lifelong", "--db", str(tmp_path / "kb.db"), *args],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)


def test_the_khepera_trains_composes_diagnoses_evaluates_reports_and_streams(tmp_path):
    def ok(*args: str) -> str:
        r = lifelong(tmp_path, *args)
        assert r.returncode == 0, r.stderr
        return r.stdout

    ok("train", "k1", "--trials", "1", "--episodes", "1", "--steps", "1024")
    composed = json.loads(ok("compose", "K1", "--train-missing", "--episodes", "1", "--steps", "1024"))
    arbitration = json.loads(ok("compose", "K1", "--method", "arbitration"))
    assert composed["skill"] != arbitration["skill"]
    diagnosis = json.loads(ok("diagnose", "K1", "--trials", "2", "--steps", "100", "--json"))
    names = {"hard-left", "left", "forward", "right", "hard-right"}  # its own five actions, by name
    assert diagnosis["conflicts"] and all(set(c["wanted"].values()) <= names for c in diagnosis["conflicts"])
    assert "Khepera_Arena" in ok("evaluate", "K1", "--trials", "2", "--steps", "100")
    assert "K1" in ok("report")
    ok("plot", "trajectory", str(arbitration["skill"]), "--steps", "100", "--out", str(tmp_path / "k1.png"))
    assert (tmp_path / "k1.png").stat().st_size > 0  # in the task's own test arena, not the e-puck's
    stream = json.loads(ok("--plugin", "tests.data.tiny_scale", "experiment", "stream", "--robot", "khepera",
                           "--scale", "tiny", "--json"))
    assert [row["task"] for row in stream["rows"]] == ["k1", "k3", "K1", "k2", "K4"]


@pytest.mark.parametrize(("key", "value", "message"), [
    ("test_arena", '"Nowhere"', "test_arena: unknown arena 'Nowhere'"),
    ("test_arena", '"Test_Arena_4"', "test_arena: arena Test_Arena_4 is for the e-puck, not the khepera"),
    ("suite", None, "suite.primitives: unknown task(s) k9"),
])
def test_a_bad_profile_is_named_by_file_and_key(tmp_path, key, value, message):
    text = (HERE / "khepera.profile.toml").read_text()
    if value is not None:
        text = text.replace('test_arena = "Khepera_Arena"', f"{key} = {value}")
    else:
        text = text.replace('primitives = ["k1", "k2", "k3"]', 'primitives = ["k1", "k2", "k9"]')
    bad = tmp_path / "bad.profile.toml"
    bad.write_text(text)
    code = (f"import sys; sys.path[:0] = [{str(HERE)!r}, {str(ROOT)!r}]\n"
            "import lifelong\n"
            "from lifelong.profiles import _REGISTERED\n"
            "import khepera_robot\n"
            "del _REGISTERED['khepera']\n"
            f"lifelong.register_profile({str(bad)!r})\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and f"{bad}: {message}" in r.stderr, r.stderr
