"""The example plugin (examples/plugins/lifelong-extras) used as a user would: the CLI loads it by name, its
arenas resolve by name, its tasks train, compose with the paper's and evaluate; without it every command that
needs its reward says which flag loads it, with exit 2, and leaves the knowledge base as it was."""

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "examples" / "plugins" / "lifelong-extras"
TASKS = PLUGIN / "lifelong_extras" / "tasks"
EXE = str(Path(sys.executable).with_name("lifelong"))
TINY = ["--episodes", "2", "--steps", "800", "--executor", "inline"]


def lifelong(db: Path, *args: str, plugin: bool = True) -> subprocess.CompletedProcess:
    flags = ["--plugin", "lifelong_extras"] if plugin else []
    return subprocess.run([EXE, "--db", str(db), *flags, *args], capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(PLUGIN)})


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def knowledge_base(tmp_path_factory) -> Path:
    db = tmp_path_factory.mktemp("extras") / "kb.db"
    for name in ("p4", "p5", "p6", "C5", "C6", "C7"):
        r = lifelong(db, "add-task", name, "--from-file", str(TASKS / f"{name}.toml"))
        assert r.returncode == 0, r.stderr
    for task in ("p4", "p5", "p6"):
        r = lifelong(db, "train", task, *TINY)
        assert r.returncode == 0, r.stderr
    r = lifelong(db, "compose", "C5", "--train-missing", *TINY[:4])
    assert r.returncode == 0, r.stderr
    return db


def test_the_plugins_tasks_train_compose_and_evaluate(knowledge_base):
    r = lifelong(knowledge_base, "evaluate", "C5", "--trials", "2", "--episodes", "1", "--steps", "200", "--json")
    assert r.returncode == 0, r.stderr
    assert '"arena": "Light_Obstacles_Arena"' in r.stdout
    report = lifelong(knowledge_base, "report")
    assert report.returncode == 0 and "C5" in report.stdout and "p6" in report.stdout


@pytest.mark.parametrize("command", [
    ["train", "p4", *TINY], ["evaluate", "p5", "--trials", "1", "--episodes", "1", "--steps", "50"],
    ["compose", "C5", "--fine-tune", "1", "--steps", "800"], ["evaluate", "C5", "--random", "--trials", "1"],
    ["compose", "C5", "--method", "ensemble"], ["compose", "C5", "--method", "arbitration"],
])
def test_without_the_plugin_every_command_names_the_flag_and_stores_nothing(knowledge_base, command):
    before = digest(knowledge_base)
    r = lifelong(knowledge_base, *command, plugin=False)
    assert r.returncode == 2, r.stderr
    assert "--plugin lifelong_extras" in r.stderr and "Traceback" not in r.stderr
    assert digest(knowledge_base) == before


def test_a_plugin_arena_is_unknown_without_the_plugin(tmp_path):
    r = lifelong(tmp_path / "kb.db", "add-task", "p4", "--from-file", str(TASKS / "p4.toml"), plugin=False)
    assert r.returncode == 2 and "unknown arena 'Light_Arena'" in r.stderr and "--plugin" in r.stderr


def test_the_plugin_measurement_runs_at_a_tiny_scale(tmp_path):
    r = subprocess.run([sys.executable, str(PLUGIN / "measure.py"), "--db", str(tmp_path / "m.db"), "--episodes",
                        "1", "--steps", "500", "--seeds", "1", "--trials", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "(learned - random) / (expert - random)" in r.stdout and "C7:" in r.stdout
