"""The package as a user installs it: one import root, a version, ``python -m lifelong``, and a user's own
folders named ``cli``, ``arenas`` or ``skills_db`` on the Python path shadowing nothing."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

import lifelong

ROOT = Path(__file__).resolve().parents[1]


def users_project(folder: Path, lifelong_folder: bool = True) -> Path:
    """A folder holding packages of a user's own with lifelong's generic sub-package names, and a plain folder
    named ``lifelong``. (An editable install cannot take the last: Python's path finder makes that folder a
    namespace package before setuptools' editable finder is asked.)"""
    folder.mkdir(exist_ok=True)
    for name in ("cli", "arenas", "skills_db"):
        (folder / name).mkdir()
        (folder / name / "__init__.py").write_text("raise ImportError('the user package was imported')\n")
    (folder / "cli" / "main.py").write_text("raise ImportError('the user cli.main was imported')\n")
    if lifelong_folder:
        (folder / "lifelong").mkdir()  # a folder of the user's files, no package
        (folder / "lifelong" / "notes.txt").write_text("mine\n")
    return folder


def run(exe: Path | str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {"PATH": os.environ["PATH"], "PYTHONPATH": ".", "HOME": str(cwd)}
    return subprocess.run([str(exe), *args], cwd=cwd, env=env, capture_output=True, text=True)


def test_the_version_comes_from_the_metadata():
    import importlib.metadata

    assert lifelong.__version__ == importlib.metadata.version("lifelong")


def test_a_users_folders_named_like_ours_shadow_nothing(tmp_path):
    exe = Path(sys.executable).with_name("lifelong")
    project = users_project(tmp_path, lifelong_folder=False)
    r = run(exe, "--db", "kb.db", "report", "--json", cwd=project)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    r = run(sys.executable, "-m", "lifelong", "--version", cwd=project)
    assert r.returncode == 0 and r.stdout.strip() == f"lifelong {lifelong.__version__}", r.stderr


@pytest.mark.slow
def test_the_wheel_installs_one_import_root_and_runs_beside_a_users_folders(tmp_path):
    wheels, source = tmp_path / "wheels", tmp_path / "source"  # built from a copy: the tree gets no build/
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "out", "build", "*.egg-info", "*.db",
                                                                 "__pycache__", "tests"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                    str(wheels), str(source)], check=True, capture_output=True)
    wheel = next(wheels.glob("lifelong-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        top = next(n for n in z.namelist() if n.endswith("top_level.txt"))
        assert z.read(top).decode().split() == ["lifelong"]
        assert not [n for n in z.namelist() if n.startswith(("tests/", "cli/", "arenas/", "skills_db/"))]
    # a fresh venv that sees this one's site-packages for the dependencies, and the wheel installed in it
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=False, with_pip=False)
    site = next((env_dir / "lib").glob("python*/site-packages"))
    (site / "deps.pth").write_text("\n".join(p for p in sys.path if p.endswith("site-packages")) + "\n")
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
                    str(wheel)], check=True, capture_output=True)
    project = users_project(tmp_path / "project")
    r = run(python, "-c", "import lifelong, lifelong.cli.main, lifelong.arenas; print(lifelong.arenas.__file__)",
            cwd=project)
    assert r.returncode == 0 and str(site) in r.stdout, r.stderr
    r = run(env_dir / "bin" / "lifelong", "--db", "kb.db", "report", "--json", cwd=project)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    tasks = json.loads(r.stdout)  # a fresh library stores nothing: the built-in tasks are listed as such
    assert {"p1", "C4", "b1"} <= {t["name"] for t in tasks} and all(t["builtin"] for t in tasks)
    r = run(python, "-c", "from lifelong.profiles.epuck_kinds import task_file; print(task_file('O1').read_text())",
            cwd=project)
    assert r.returncode == 0 and 'or = ["p1", "p3"]' in r.stdout, r.stderr  # the kinds' task files ship
