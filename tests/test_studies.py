"""The research scripts in studies/ still run (at a tiny scale): each backs a claim in docs/."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"


def test_c2_tradeoff_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "c2_tradeoff.py"), "--episodes", "1", "--steps",
                        "512", "--seeds", "1", "--test-steps", "50"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "switch: p3 on black, else p2" in r.stdout and "C2 from scratch" in r.stdout
    assert "waits at black's edge" in r.stdout and "progress" in r.stdout


def test_sweep_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "sweep.py"), "p1", "--episodes", "1", "--steps",
                        "256", "--seeds", "1", "--set", "robots=4,n_steps=4"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "defaults" in r.stdout and "robots=4, n_steps=4" in r.stdout


def test_c1_trap_example_runs():
    r = subprocess.run([sys.executable, str(STUDIES / "c1_trap.py"), "--episodes", "1", "--steps", "256",
                        "--seeds", "1", "--gamma", "0.9", "--reward", "grow", "--robots", "2", "--test-steps", "100"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "reward grow, gamma 0.9" in r.stdout and "p1 alone" in r.stdout and "normalized" in r.stdout


def test_trap_spots_example_runs(tmp_path):
    from lifelong import Budget, Library, TrainRun

    lib = Library(str(tmp_path / "t.db"))
    lib.add_builtin_tasks()
    lib.train_tagged([TrainRun("x/C1/t0", "C1")], Budget(1, 256), executor="inline")
    r = subprocess.run([sys.executable, str(STUDIES / "trap_spots.py"), str(tmp_path / "t.db"), "x/C1",
                        "--trials", "1", "--robots", "2", "--steps", "300", "--stuck", "3"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "of 2 robots (1 skills x 2) stuck on black for 3 steps" in r.stdout
    missing = subprocess.run([sys.executable, str(STUDIES / "trap_spots.py"), str(tmp_path / "t.db"),
                              "nope"], capture_output=True, text=True, timeout=300)
    assert missing.returncode != 0 and "no skill tagged nope/t0" in missing.stderr


def test_weight_matching_study_runs(tmp_path, monkeypatch, capsys):
    import importlib.util

    from lifelong import Library, experiments
    from lifelong.experiments import Scale

    monkeypatch.setitem(experiments.SCALES, "tiny", Scale("tiny", 1, 256, 2, 1, 50))
    experiments.finetune_cost(Library(str(tmp_path / "t.db")), "tiny", executor="inline", starts=("1",),
                              fractions=(0.5,))
    spec = importlib.util.spec_from_file_location("weight_matching", STUDIES / "weight_matching.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    monkeypatch.setattr(sys, "argv", ["weight_matching.py", str(tmp_path / "t.db"), "--scale", "tiny"])
    study.main()
    out = capsys.readouterr().out
    assert "weight matching, different seeds" in out and "C4:" in out
