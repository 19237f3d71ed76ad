"""Skills that travel: lifelong export / lifelong import, and every bad bundle refused with the target untouched."""

import hashlib
import json
import zipfile
from pathlib import Path

import pytest

from lifelong import Budget, Library, TrainRun
from tests.helpers import invoke, snapshot


@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> Path:
    """A fine-tuned composed C1 skill, exported with its lineage (p1, p3, the composed skill)."""
    folder = tmp_path_factory.mktemp("source")
    lib = Library(str(folder / "kb.db"))
    ids = lib.train_tagged([TrainRun("b/p1", "p1"), TrainRun("b/p3", "p3")], Budget(1, 128), "inline")
    composed = lib.compose_skills("C1", [ids["b/p1"], ids["b/p3"]], "1")
    tuned = lib.fine_tune(composed, Budget(1, 128))
    lib.evaluate(tuned, trials=2, episodes=1, steps=50)
    lib.close()
    r = invoke(folder / "kb.db", "export", str(tuned), "--to", str(folder / "c1.zip"))
    assert r.exit_code == 0, r.output
    assert sorted(json.loads(r.stdout)["skills"]) == sorted([ids["b/p1"], ids["b/p3"], composed, tuned])
    return folder / "c1.zip"


def rewritten(bundle: Path, out: Path, change) -> Path:
    """A copy of ``bundle`` whose parts ``change(parts)`` edited, with or without a manifest that agrees."""
    with zipfile.ZipFile(bundle) as zf:
        parts = {n: zf.read(n) for n in zf.namelist()}
    manifest = change(parts)
    with zipfile.ZipFile(out, "w") as zf:
        for name, blob in parts.items():
            zf.writestr(name, json.dumps(manifest).encode() if name == "manifest.json" and manifest else blob)
    return out


def test_an_imported_skill_keeps_its_lineage_and_scores_the_same(bundle, database_url):
    """From a SQLite library into a fresh one on each back end (SQLite -> PostgreSQL included)."""
    source = Library(str(bundle.parent / "kb.db"))
    tuned = source.latest_skill_id("C1", origin="fine-tuned")
    r = invoke(database_url, "import", str(bundle))
    assert r.exit_code == 0, r.output
    mapping = {int(k): v for k, v in json.loads(r.stdout)["skills"].items()}
    target = Library(database_url)
    info = target.skill_info(mapping[tuned])
    assert info.origin == "fine-tuned" and info.run is not None and len(info.evaluations) == 1
    (parent,) = info.parents
    assert parent.role == "fine-tuned-from" and [p.task for p in target.skill_info(parent.skill).parents] == [
        "p1", "p3"]
    ours = target.evaluate(mapping[tuned], trials=3, episodes=1, steps=200, seed=123)
    theirs = source.evaluate(tuned, trials=3, episodes=1, steps=200, seed=123)
    assert ours.per_trial == theirs.per_trial
    again = json.loads(invoke(database_url, "import", str(bundle)).stdout)  # nothing new the second time
    assert sorted(again["reused_skills"]) == sorted(mapping.values()) and again["tasks_added"] == []


def tamper_weight(parts):
    name = next(n for n in parts if n.endswith("-actor.safetensors"))
    blob = bytearray(parts[name])
    blob[-1] ^= 0xFF
    parts[name] = bytes(blob)


def newer_format(parts):
    manifest = json.loads(parts["manifest.json"])
    return manifest | {"format": 99}


def bad_fidelity(parts):
    """A skill record that says its fidelity is 2 (a share must be in [0, 1]), the manifest made to agree."""
    skills = json.loads(parts["skills.json"])
    skills[-1]["fidelity"] = 2
    parts["skills.json"] = json.dumps(skills).encode()
    manifest = json.loads(parts["manifest.json"])
    manifest["parts"]["skills.json"] = hashlib.sha256(parts["skills.json"]).hexdigest()
    return manifest


@pytest.mark.parametrize("damage,needle", [
    ("truncated", "not a readable bundle"),
    (tamper_weight, "do not match their sha256"),
    (newer_format, "newer than this lifelong reads"),
    (bad_fidelity, "fidelity must be a share in [0, 1], got 2"),
    ("conflict", "another definition"),
])
def test_a_bad_bundle_is_refused_and_the_target_left_byte_identical(bundle, tmp_path, damage, needle):
    target = tmp_path / "target"
    target.mkdir()
    lib = Library(str(target / "kb.db"))
    if damage == "conflict":  # this library's p1 reads other features
        import lifelong

        lib.add_task(lifelong.primitive("p1", "lifelong.rewards:avoid_obstacles", ["pFR"], "Training_Arena_1"))
    lib.close()
    if damage == "truncated":
        bad = tmp_path / "bad.zip"
        bad.write_bytes(bundle.read_bytes()[: bundle.stat().st_size // 2])
    elif damage == "conflict":
        bad = bundle
    else:
        bad = rewritten(bundle, tmp_path / "bad.zip", damage)
    before = snapshot(target)
    r = invoke(target / "kb.db", "import", str(bad))
    assert r.exit_code == 2 and needle in " ".join(r.output.split()) and "Traceback" not in r.output
    assert snapshot(target) == before


def test_a_reward_the_importer_lacks_is_named_not_imported(bundle, tmp_path):
    def foreign_reward(parts):
        tasks = json.loads(parts["tasks.json"])
        for task in tasks:
            if task["name"] == "p3":
                task["spec"]["reward"] = "mypkg.rewards:seek"
        parts["tasks.json"] = json.dumps(tasks).encode()
        manifest = json.loads(parts["manifest.json"])
        manifest["parts"]["tasks.json"] = hashlib.sha256(parts["tasks.json"]).hexdigest()
        return manifest

    foreign = rewritten(bundle, tmp_path / "foreign.zip", foreign_reward)
    r = invoke(tmp_path / "kb.db", "import", str(foreign))
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["missing_rewards"] == ["mypkg.rewards:seek"]
    assert "mypkg.rewards:seek is not registered" in " ".join(r.output.split())
    assert invoke(tmp_path / "kb.db", "train", "p3", "--episodes", "1", "--steps", "16").exit_code == 2


def test_export_to_a_folder_or_an_unwritable_place(bundle, tmp_path):
    """A folder is bad input (exit 2, the fix named); a place the system refuses is a runtime failure (exit 1)
    naming the file; neither leaves a file behind, and a bundle is written whole or not at all."""
    db = bundle.parent / "kb.db"
    out = tmp_path / "out"
    out.mkdir()
    r = invoke(db, "export", "1", "--to", str(out))
    assert r.exit_code == 2 and f"{out} is a folder: give the bundle's file name" in " ".join(r.output.split())
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    r = invoke(db, "export", "1", "--to", str(blocker / "x.zip"))  # its folder would have to be a file
    assert r.exit_code == 1 and f"cannot write {blocker / 'x.zip'}" in " ".join(r.output.split()), r.output
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a-file", "out"]
    r = invoke(db, "export", "1", "--to", str(out / "deeper" / "p1.zip"))
    assert r.exit_code == 0 and [p.name for p in (out / "deeper").iterdir()] == ["p1.zip"], r.output


# --- content: a manifest recomputed after the change proves nothing, so the content itself is checked ----------


def recomputed(edit):
    """A damage that edits the parts and recomputes every sha256, as a careless (or hostile) tool would."""
    def change(parts):
        edit(parts)
        return {"format": 1, "parts": {n: hashlib.sha256(b).hexdigest() for n, b in parts.items()
                                       if n != "manifest.json"}}
    return change


def edit_skill(field, value, which=-1):
    def edit(parts):
        skills = json.loads(parts["skills.json"])
        if value is KeyError:
            del skills[which][field]
        else:
            skills[which][field] = value(skills[which][field]) if callable(value) else value
        parts["skills.json"] = json.dumps(skills).encode()
    return edit


def nan_weight(parts):
    import torch
    from safetensors.torch import load, save

    name = next(n for n in sorted(parts) if n.endswith("-actor.safetensors") and "init" not in n)
    state = load(parts[name])
    key = sorted(state)[0]
    state[key].view(-1)[0] = float("nan")
    parts[name] = save({k: v.contiguous() for k, v in state.items()})
    assert not torch.isfinite(load(parts[name])[key]).all()


def broken_header(parts):
    name = next(n for n in sorted(parts) if n.endswith("-actor.safetensors"))
    parts[name] = b"\xff" * 8 + parts[name][8:]


def garbage_weights(parts):
    name = next(n for n in sorted(parts) if n.endswith("-critic.safetensors") and "init" not in n)
    parts[name] = b"garbage instead of weights"


def edit_task(edit):
    def change(parts):
        tasks = json.loads(parts["tasks.json"])
        edit(tasks)
        parts["tasks.json"] = json.dumps(tasks).encode()
    return change


def edit_evaluation(field, value):
    def edit(parts):
        skills = json.loads(parts["skills.json"])
        skills[-1]["evaluations"][0][field] = value
        parts["skills.json"] = json.dumps(skills).encode()
    return edit


def nan_obstacle(tasks):
    arena = tasks[0]["spec"]["scaffold_arena"]
    arena["obstacles"][0]["center"][0] = float("nan")


def deeply_nested(parts):
    parts["tasks.json"] = b"[" * 200_000 + b"]" * 200_000


def nul_in_a_string(parts):
    skills = json.loads(parts["skills.json"])
    skills[0]["tag"] = "b/p1\x00"
    parts["skills.json"] = json.dumps(skills).encode()


@pytest.mark.parametrize("damage,needle", [
    (nan_weight, "hold NaN or infinite values"),
    (broken_header, "is not valid safetensors"),
    (garbage_weights, "is not valid safetensors"),
    (edit_skill("architecture", lambda a: a | {"inputs": 13}), "the network reads 13 inputs"),
    (edit_skill("features", lambda f: f[:-1]), "the skill lists 11 features"),
    (edit_skill("seed", "abc"), "seed: Input should be a valid integer"),
    (edit_skill("parents", [[999, "fine-tuned-from"]]), "lineage names skills [999]"),
    (edit_skill("task", "C9"), "a task the bundle does not hold"),
    (edit_skill("origin", KeyError), "origin: Field required"),
    (edit_skill("representation", "1"), "representation: Input should be 1 or 2"),
    # every field bounded, every resource bounded before work (issue 50, items 12-15)
    (edit_skill("hyperparameters", None), "hyperparameters: Input should be a valid dictionary"),
    (edit_task(nan_obstacle), "finite number"),
    (edit_skill("seed", -1), "seed: Input should be greater than or equal to 0"),
    (edit_skill("seed", 2**63), "seed: Input should be less than or equal to 2147483647"),
    (edit_skill("run", lambda r: r | {"episodes": -3}), "run.episodes: Input should be greater than or equal to 1"),
    (edit_skill("run", lambda r: r | {"wall_time": -1.0}), "run.wall_time: Input should be greater than or equal"),
    (edit_skill("run", lambda r: r | {"episode_rewards": [float("inf")]}), "must be a finite number"),
    (edit_evaluation("trials", 0), "trials: Input should be greater than or equal to 1"),
    (edit_evaluation("per_trial", [["a"]]), "per_trial.0.0"),
    (edit_evaluation("mean", float("nan")), "mean: must be a finite number"),
    (edit_skill("origin", "trained", which=2), "a trained skill has no parents"),
    (edit_skill("tag", "x" * 201), "tag: String should have at most 200 characters"),
    (nul_in_a_string, "NUL character"),
    (edit_skill("arena", None), "arena: Input should be a valid string"),
    (edit_skill("features", lambda f: [f[0]] * len(f)), "more than once"),
    (edit_skill("architecture", lambda a: a | {"hidden": 50_000_000}), "more than a bundle may hold"),
    (edit_skill("hyperparameters", lambda h: h | {"learning_rate": "fast"}), "not a configuration of its learner, a2c"),
    (deeply_nested, "nested too deeply"),
], ids=["nan", "header", "garbage", "inputs-13", "short-features", "seed-abc", "lineage", "task", "no-origin",
        "representation-str", "hyperparameters-null", "nan-obstacle", "negative-seed", "seed-2**63",
        "negative-episodes", "negative-wall-time", "inf-reward", "zero-trials", "string-rewards", "nan-mean",
        "relabelled", "long-tag", "nul", "arena-null", "duplicate-features", "huge-network", "bad-hyperparameters",
        "nested"])
def test_a_bundle_whose_content_is_wrong_is_refused_even_with_a_recomputed_manifest(bundle, tmp_path, damage,
                                                                                     needle):
    bad = rewritten(bundle, tmp_path / "bad.zip", recomputed(damage))
    target = tmp_path / "target"
    target.mkdir()
    Library(str(target / "kb.db")).close()
    before = snapshot(target)
    r = invoke(target / "kb.db", "import", str(bad))
    assert r.exit_code == 2 and needle in r.output and "nothing was imported" in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1 and snapshot(target) == before
    fresh = tmp_path / "fresh"  # a knowledge base that did not exist is not created by a refused import
    fresh.mkdir()
    assert invoke(fresh / "new.db", "import", str(bad)).exit_code == 2 and not any(fresh.iterdir())


def test_a_corrupt_deflate_stream_is_bad_input(bundle, tmp_path):
    data = bytearray(bundle.read_bytes())
    with zipfile.ZipFile(bundle) as zf:
        info = next(i for i in zf.infolist() if i.filename == "skills.json")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for k in range(start + 4, start + 40):
        data[k] ^= 0x5A
    bad = tmp_path / "deflate.zip"
    bad.write_bytes(bytes(data))
    r = invoke(tmp_path / "kb.db", "import", str(bad))
    assert r.exit_code == 2 and "not a readable bundle" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "kb.db").exists()


@pytest.mark.slow
def test_imports_at_once_into_one_empty_knowledge_base_all_succeed(bundle, database_url):
    """Three coordinators import the same bundle at once: one stores it, the others retry and reuse it."""
    import subprocess
    import sys

    Library(database_url).close()  # the schema, made once (opening migrates it)
    exe = Path(sys.executable).with_name("lifelong")
    runs = [subprocess.Popen([str(exe), "--db", database_url, "import", str(bundle)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [(p.wait(timeout=120), *p.communicate()) for p in runs]
    assert all(code == 0 for code, _, _ in outs), [err for _, _, err in outs]
    lib = Library(database_url)
    tasks = {t.name: t for t in lib.report()}
    assert len(tasks["C1"].skills) == 2 and len(tasks["p1"].skills) == 1  # each skill once
    lib.close()


def test_the_zip_directory_is_checked_before_any_member_is_unpacked(bundle, tmp_path, monkeypatch):
    from lifelong.skills_db import bundle as bundles

    with zipfile.ZipFile(bundle) as zf:
        parts = {n: zf.read(n) for n in zf.namelist()}
    cases = {}
    cases["lzma"] = tmp_path / "lzma.zip"  # a method the reader does not unpack
    with zipfile.ZipFile(cases["lzma"], "w", zipfile.ZIP_LZMA) as zf:
        for name, blob in parts.items():
            zf.writestr(name, blob)
    cases["encrypted"] = tmp_path / "encrypted.zip"  # the encryption flag set on a member (zipfile cannot write
    data = bytearray(bundle.read_bytes())           # one: the flag bits of its directory entry are set by hand)
    at = data.find(b"PK\x01\x02")
    while data[at + 46:at + 46 + len(b"skills.json")] != b"skills.json":
        at = data.find(b"PK\x01\x02", at + 4)
    data[at + 8] |= 0x1
    cases["encrypted"].write_bytes(bytes(data))
    cases["unlisted"] = tmp_path / "unlisted.zip"  # a member the manifest does not list is never unpacked
    with zipfile.ZipFile(cases["unlisted"], "w", zipfile.ZIP_DEFLATED) as zf:
        for name, blob in parts.items():
            zf.writestr(name, blob)
        zf.writestr("extra.bin", b"\0" * 2_000_000)
    unpacked: list[str] = []
    real = bundles._read
    monkeypatch.setattr(bundles, "_read", lambda zf, info: unpacked.append(info.filename) or real(zf, info))
    for case, needle in (("lzma", "packed by a method"), ("encrypted", "is encrypted"),
                         ("unlisted", "unlisted ['extra.bin']")):
        unpacked.clear()
        r = invoke(tmp_path / f"{case}.db", "import", str(cases[case]))
        assert r.exit_code == 2 and needle in r.output and not (tmp_path / f"{case}.db").exists(), r.output
        assert "extra.bin" not in unpacked and (case == "unlisted" or unpacked == [])
    monkeypatch.setattr(bundles, "MAX_PART", 1_000)  # a member larger than a part may be: refused unread
    unpacked.clear()
    r = invoke(tmp_path / "big.db", "import", str(bundle))
    assert r.exit_code == 2 and "more than a bundle's part may" in r.output and unpacked == [], r.output


def test_a_manifest_nested_past_recursion_is_refused_plainly(bundle, tmp_path):
    with zipfile.ZipFile(bundle) as zf:
        parts = {n: zf.read(n) for n in zf.namelist()}
    parts["manifest.json"] = b"[" * 200_000 + b"]" * 200_000
    bad = tmp_path / "nested.zip"
    with zipfile.ZipFile(bad, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, blob in parts.items():
            zf.writestr(name, blob)
    r = invoke(tmp_path / "kb.db", "import", str(bad))
    assert r.exit_code == 2 and "has no valid manifest.json" in r.output and not (tmp_path / "kb.db").exists()
