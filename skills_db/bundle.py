"""Skills that travel between knowledge bases: a bundle is a zip of JSON metadata and safetensors weights, with a
manifest holding the sha256 of every part. Nothing in it is code, and nothing is unpickled.

Layout (format 1):

- ``manifest.json``: ``{"format": 1, "parts": {path: sha256}}``, every other file listed;
- ``tasks.json``: the tasks, constituents before the compounds built on them, each with its full spec;
- ``initializations.json`` and ``skills.json``: their metadata, weights named by path, lineage by bundle ref;
- ``weights/*.safetensors``: the blobs, byte for byte as stored.

A bundle holds the skills asked for and their whole lineage (the skills they were composed or fine-tuned from,
down to the trained ones), their tasks and their initial networks, with runs and evaluations.
"""

from __future__ import annotations

import contextlib
import json
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lifelong.skills_db import repository as repo
from lifelong.skills_db.errors import KnowledgeBaseError
from lifelong.skills_db.models import EvaluationRow, InitRow, RunRow, SkillParent, SkillRow, TaskConstituent, TaskRow
from lifelong.skills_db.weights import sha256_of
from sqlalchemy import select
from sqlalchemy.orm import Session

FORMAT = 1


class BundleError(KnowledgeBaseError):
    """A bundle that cannot be imported: damaged, tampered with, of a newer format, or in conflict with the
    target knowledge base. Nothing of it was stored."""


@dataclass
class Imported:
    """What an import did: bundle skill ref -> skill id in the target, and the tasks added or found equal."""

    skills: dict[int, int] = field(default_factory=dict)
    reused_skills: list[int] = field(default_factory=list)
    tasks_added: list[str] = field(default_factory=list)
    tasks_reused: list[str] = field(default_factory=list)
    rewards: list[str] = field(default_factory=list)
    """The primitive tasks' reward references (``module:function``): code the importing process must provide."""


# --- export -----------------------------------------------------------------------------------------------------

def export_bundle(session: Session, skill_ids: list[int], path: str | Path) -> list[int]:
    """Write the skills, their lineage, tasks and initializations to ``path``; returns every skill id written."""
    skills: dict[int, SkillRow] = {}
    todo = [repo.get_skill(session, i) for i in skill_ids]
    while todo:
        skill = todo.pop()
        if skill.id not in skills:
            skills[skill.id] = skill
            todo += [p.parent for p in skill.parents]
    tasks: dict[str, TaskRow] = {}

    def add_task(task: TaskRow) -> None:
        for part in task.constituents:
            add_task(part)
        tasks.setdefault(task.name, task)

    for skill in sorted(skills.values(), key=lambda k: k.id):
        add_task(skill.task)
    parts: dict[str, bytes] = {}
    inits = {}
    for skill in skills.values():
        if skill.init is not None and skill.init.id not in inits:
            init = skill.init
            parts[f"weights/init-{init.id}-actor.safetensors"] = init.actor_weights
            parts[f"weights/init-{init.id}-critic.safetensors"] = init.critic_weights
            inits[init.id] = {"ref": init.id, "features": init.features, "architecture": init.architecture,
                              "seed": init.seed, "actor": f"weights/init-{init.id}-actor.safetensors",
                              "critic": f"weights/init-{init.id}-critic.safetensors"}
    records = []
    for skill in sorted(skills.values(), key=lambda k: k.id):  # ids grow with time: parents come first
        parts[f"weights/{skill.id}-actor.safetensors"] = skill.actor_weights
        parts[f"weights/{skill.id}-critic.safetensors"] = skill.critic_weights
        run = skill.run
        records.append({
            "ref": skill.id, "task": skill.task.name, "origin": skill.origin, "method": skill.method,
            "coefficients": skill.coefficients, "fidelity": skill.fidelity, "representation": skill.representation,
            "features": skill.features,
            "architecture": skill.architecture, "hyperparameters": skill.hyperparameters, "seed": skill.seed,
            "arena": skill.arena, "tag": skill.tag, "init": skill.init_id,
            "actor": f"weights/{skill.id}-actor.safetensors", "critic": f"weights/{skill.id}-critic.safetensors",
            "parents": [[p.parent_id, p.role] for p in sorted(skill.parents, key=lambda p: p.position)],
            "run": None if run is None else {
                "episodes": run.episodes, "steps_per_episode": run.steps_per_episode,
                "episode_rewards": run.episode_rewards, "steps": run.steps, "wall_time": run.wall_time,
                "package_version": run.package_version, "machine": run.machine},
            "evaluations": [{"task": e.task, "arena": e.arena, "trials": e.trials, "episodes": e.episodes,
                             "steps_per_episode": e.steps_per_episode, "per_trial": e.per_trial, "mean": e.mean,
                             "std": e.std, "seeds": e.seeds, "draws": e.draws, "purpose": e.purpose}
                            for e in skill.evaluations]})
    parts["tasks.json"] = _json([{"name": t.name, "spec": t.spec, "constituents": [c.name for c in t.constituents]}
                                 for t in tasks.values()])
    parts["initializations.json"] = _json(list(inits.values()))
    parts["skills.json"] = _json(records)
    manifest = {"format": FORMAT, "parts": {name: sha256_of(blob) for name, blob in sorted(parts.items())}}
    path = Path(path)
    if path.is_dir():
        raise BundleError(f"{path} is a folder: give the bundle's file name, e.g. {path / 'skills.lifelong.zip'}")
    partial = path.with_name(f".{path.name}.partial")  # renamed into place once whole: no half-written bundle
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("manifest.json", _json(manifest))
            for name, blob in sorted(parts.items()):
                zf.writestr(name, blob)
        os.replace(partial, path)
    except OSError as exc:  # the system refused (no such folder, read-only, disk full): say which file
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):  # nothing to remove where the folder could not be made
            partial.unlink(missing_ok=True)
    return sorted(skills)


def _json(data: Any) -> bytes:
    return json.dumps(data, indent=1, sort_keys=True).encode()


# --- import -----------------------------------------------------------------------------------------------------

MAX_PART = 256 * 2**20
"""The largest part a bundle may hold, unpacked (a skill's weights are kilobytes; a 1,000-skill bundle's
metadata a few megabytes)."""
MAX_TOTAL = 1024 * 2**20
"""The most a bundle may hold, unpacked, all parts together."""


def _members(zf: zipfile.ZipFile, path: Path) -> list[zipfile.ZipInfo]:
    """The zip's members, refused from its directory alone, before anything is unpacked: too large, encrypted,
    or packed by a method this reader does not unpack."""
    members = zf.infolist()
    for info in members:
        if info.flag_bits & 0x1:
            raise BundleError(f"{path}: {info.filename} is encrypted; a bundle is never encrypted")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise BundleError(f"{path}: {info.filename} is packed by a method lifelong does not unpack (zip method "
                              f"{info.compress_type}); a bundle is stored or deflated")
        if info.file_size > MAX_PART:
            raise BundleError(f"{path}: {info.filename} unpacks to {info.file_size:,} bytes, more than a bundle's "
                              f"part may ({MAX_PART:,})")
    if sum(i.file_size for i in members) > MAX_TOTAL:
        raise BundleError(f"{path}: the bundle unpacks to more than {MAX_TOTAL:,} bytes")
    return members


def _read(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> bytes:
    """A member's bytes, at most its declared size (a member that unpacks to more than it says is refused)."""
    with zf.open(info) as member:
        blob = member.read(info.file_size + 1)
    if len(blob) > info.file_size:
        raise zipfile.BadZipFile(f"{info.filename} unpacks to more than its declared size")
    return blob


def read_bundle(path: str | Path) -> dict[str, bytes]:
    """Every part of a bundle, verified against its manifest (format, completeness, sha256). Its members' sizes
    are checked from the zip's directory first, and only the parts the manifest lists are unpacked."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            members = {i.filename: i for i in _members(zf, path)}
            if "manifest.json" not in members:
                raise BundleError(f"{path}: the bundle has no valid manifest.json")
            manifest_blob = _read(zf, members["manifest.json"])
            listed = _listed(manifest_blob, path)
            missing, extra = sorted(set(listed) - set(members)), sorted(set(members) - set(listed) - {"manifest.json"})
            if missing or extra:
                raise BundleError(f"{path}: the bundle does not match its manifest (missing {missing or 'none'}, "
                                  f"unlisted {extra or 'none'})")
            files = {name: _read(zf, members[name]) for name in listed}
    except FileNotFoundError:
        raise BundleError(f"{path}: no such bundle") from None
    except (zipfile.BadZipFile, EOFError, OSError, zipfile.LargeZipFile, zlib.error, RuntimeError,
            NotImplementedError) as exc:
        raise BundleError(f"{path}: not a readable bundle ({exc}); it may be truncated — export it again") from None
    altered = [name for name, blob in files.items() if sha256_of(blob) != listed[name]]
    if altered:
        raise BundleError(f"{path}: {', '.join(altered)} do not match their sha256 in the manifest: the bundle was "
                          "altered or damaged")
    return files


def _listed(manifest_blob: bytes, path: Path) -> dict[str, str]:
    """The parts a manifest lists, name -> sha256, its format checked."""
    try:
        manifest = json.loads(manifest_blob)
        fmt, listed = manifest["format"], manifest["parts"]
    except (KeyError, TypeError, ValueError, RecursionError):
        raise BundleError(f"{path}: the bundle has no valid manifest.json") from None
    if not isinstance(fmt, int) or fmt > FORMAT:
        raise BundleError(f"{path}: bundle format {fmt!r} is newer than this lifelong reads (format {FORMAT}); "
                          "upgrade lifelong to import it")
    if not isinstance(listed, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in listed.items()):
        raise BundleError(f"{path}: the bundle has no valid manifest.json")
    return listed


def import_bundle(session: Session, path: str | Path) -> Imported:
    """Store a verified bundle's tasks, initializations and skills (ids mapped, lineage kept). A task of the
    same name must have the same definition (it is then reused); a skill already stored (same task, origin
    and weights) is reused too, so importing twice adds nothing. The caller's transaction keeps it atomic."""
    files = read_bundle(path)
    try:
        tasks = json.loads(files["tasks.json"])
        inits = json.loads(files["initializations.json"])
        skills = json.loads(files["skills.json"])
        done = Imported()
        for task in tasks:
            _import_task(session, task, done, path)
        init_ids = {}
        for init in inits:
            actor, critic = files[init["actor"]], files[init["critic"]]
            digest = sha256_of(actor + critic)
            row = session.scalar(select(InitRow).where(InitRow.sha256 == digest))
            if row is None:
                row = InitRow(features=init["features"], architecture=init["architecture"], seed=init["seed"],
                              actor_weights=actor, critic_weights=critic, sha256=digest)
                session.add(row)
                session.flush()
            init_ids[init["ref"]] = row.id
        for skill in skills:
            _import_skill(session, skill, files, init_ids, done)
    except (KeyError, TypeError, ValueError) as exc:
        raise BundleError(f"{path}: the bundle's metadata is not what format {FORMAT} holds ({exc!r})") from None
    return done


def _fidelity(value: object) -> float | None:
    """A bundle's fidelity (absent in bundles written before it was stored): None or a share in [0, 1]."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise ValueError(f"fidelity must be a share in [0, 1], got {value!r}")
    return float(value)


def _import_task(session: Session, task: dict, done: Imported, path: str | Path) -> None:
    spec = task["spec"]
    existing = repo.find_task(session, task["name"])
    if existing is not None:
        if existing.spec != spec:
            raise BundleError(f"{path}: task {task['name']!r} is already in this knowledge base with another "
                              "definition; import into another knowledge base, or rename one of them")
        done.tasks_reused.append(task["name"])
    else:
        row = TaskRow(name=spec["name"], kind=spec["kind"], description=spec.get("description", ""),
                      reward=spec.get("reward"), features=list(spec["features"]),
                      scaffold_arena=spec["scaffold_arena"], test_arena=spec["test_arena"], spec=spec)
        session.add(row)
        session.flush()
        for name in task["constituents"]:
            session.add(TaskConstituent(task_id=row.id, constituent_id=repo.get_task(session, name).id))
        session.flush()
        done.tasks_added.append(task["name"])
    if spec.get("reward") and spec["reward"] not in done.rewards:
        done.rewards.append(spec["reward"])


def _import_skill(session: Session, skill: dict, files: dict[str, bytes], init_ids: dict[int, int],
                  done: Imported) -> None:
    actor, critic = files[skill["actor"]], files[skill["critic"]]
    task = repo.get_task(session, skill["task"])
    same = session.scalar(select(SkillRow).where(
        SkillRow.task_id == task.id, SkillRow.origin == skill["origin"], SkillRow.actor_sha256 == sha256_of(actor),
        SkillRow.critic_sha256 == sha256_of(critic)).limit(1))
    if same is not None:
        done.skills[skill["ref"]] = same.id
        done.reused_skills.append(same.id)
        return
    version = repo.next_version(session, task)
    tag = skill["tag"]
    if tag is not None and repo.skill_by_tag(session, tag) is not None:
        tag = None  # tags name runs within one knowledge base; a clash keeps the target's
    row = SkillRow(task_id=task.id, version=version, origin=skill["origin"], method=skill["method"],
                   coefficients=skill["coefficients"], fidelity=_fidelity(skill.get("fidelity")),
                   representation=skill["representation"],
                   features=skill["features"], architecture=skill["architecture"],
                   hyperparameters=skill["hyperparameters"], seed=skill["seed"], arena=skill["arena"],
                   actor_weights=actor, actor_sha256=sha256_of(actor), critic_weights=critic,
                   critic_sha256=sha256_of(critic), init_id=init_ids.get(skill["init"]), tag=tag)
    for position, (parent, role) in enumerate(skill["parents"]):
        row.parents.append(SkillParent(parent_id=done.skills[parent], role=role, position=position))
    if skill["run"] is not None:
        row.run = RunRow(**skill["run"])
    session.add(row)
    session.flush()
    for e in skill["evaluations"]:
        session.add(EvaluationRow(skill_id=row.id, **e))
    session.flush()
    done.skills[skill["ref"]] = row.id

