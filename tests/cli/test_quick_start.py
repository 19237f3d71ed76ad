"""Every command imports only what it uses: ``--help``, ``--version`` and the commands that read the knowledge
base or define a task load neither torch, numba, the simulator nor Gymnasium (docs/performance.md, "The CLI's
start"). Each runs in a fresh interpreter, which then names the heavy modules it holds."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("torch", "numba", "lifelong.arenas.world", "lifelong.agents.a2c", "matplotlib", "gymnasium", "alembic")
PROBE = """
import json, runpy, sys
sys.argv = ["lifelong", *sys.argv[1:]]
try:
    runpy.run_module("lifelong", run_name="__main__")
except SystemExit as exit:
    code = exit.code
print(json.dumps({"code": code, "heavy": [m for m in HEAVY if m in sys.modules]}), file=sys.stderr)
""".replace("HEAVY", repr(HEAVY))


def loaded(*args: str, cwd=None) -> tuple[int, list[str]]:
    r = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=cwd, timeout=120)
    result = json.loads(r.stderr.strip().splitlines()[-1])
    return result["code"], result["heavy"]


@pytest.mark.parametrize("args", [("--version",), ("--help",), ("report", "--help")])
def test_help_and_version_load_nothing_heavy(args):
    code, heavy = loaded(*args)
    assert code in (0, None) and heavy == [], heavy


def test_reading_and_defining_load_nothing_heavy(tmp_path):
    db = str(tmp_path / "kb.db")
    steps = [("--db", db, "add-task", "px", "--reward", "lifelong.rewards:avoid_black", "--features", "gL",
              "--arena", "Training_Arena_3"),
             ("--db", db, "add-task", "Cx", "--and", "px", "--and", "p1"),
             ("--db", db, "report"), ("--db", db, "show", "Cx"), ("--db", db, "report", "--json")]
    for args in steps:
        code, heavy = loaded(*args, cwd=tmp_path)
        assert code in (0, None), args
        # the first command creates the knowledge base: alembic migrates it; the others find it up to date
        assert [m for m in heavy if not (m == "alembic" and args is steps[0])] == [], \
            f"{' '.join(args[2:])} loaded {heavy}"
