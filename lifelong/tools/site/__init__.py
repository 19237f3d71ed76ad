"""The knowledge base as a static site (``lifelong report --html DIR``): plain files that open from disk, with
no server, no network and no script.

- ``index.html``: every task as a tree of ANDs and ORs, per robot, with its skills and its best skill's score;
  the experiments stored.
- ``tasks/NAME.html``: a task's definition, skills, lineage graph, training curves, every evaluation on its
  reward (normalized where a scratch skill and a random baseline share the test) and its best skill's path.
- ``skills/ID.html``: a skill's architecture, hyperparameters, hashes, run, lineage up and down, evaluations.
- ``experiments/NAME.html``: an experiment's table and figures, from the result it stored.

The site is written to a folder beside ``DIR`` and then swapped in, so a rerun replaces it whole (no stale
page survives) and a reader never sees half of one. A skill's page is named by its id, a task's by its name,
so their addresses stay.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from lifelong.errors import InputError
from lifelong.paths import output_folder
from lifelong.rooms.views import StoredExperiment
from lifelong.tools.site import pages
from lifelong.tools.site.pages import TaskEntry
from lifelong.tools.site.scores import Scores

if TYPE_CHECKING:
    from lifelong.library import Library
    from lifelong.rooms.views import LibraryContents, SkillInfo
    from lifelong.tasks import TaskSpec

MARKER = ".lifelong-site"
"""The file that marks a folder as a site this command wrote, and so one it may replace."""
STYLE = Path(__file__).with_name("style.css")
TRAJECTORY_STEPS = 1000


@dataclass(frozen=True)
class Site:
    """What ``write_site`` wrote."""

    directory: str
    pages: int
    tasks: int
    skills: int
    experiments: int
    trajectories: int
    wall_time_s: float

    def to_dict(self) -> dict:
        return self.__dict__.copy()


def site_folder(directory: str | Path) -> Path:
    """``directory`` as a site to (re)write, checked before any work: not a file, not under one, and either
    new, empty, or a site this command wrote (a folder of other files is never replaced)."""
    path = output_folder(directory, "site")
    if path.is_dir() and any(path.iterdir()) and not (path / MARKER).is_file():
        raise InputError(f"{path} holds files that are not a site `lifelong report --html` wrote; give a new or "
                         "empty folder (the site replaces the whole folder)")
    parent = path.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot make the folder {parent}: {exc.strerror}; give --html a folder you can "
                         "write") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write in {parent}; give --html a folder you can write")
    return path


def _swap(directory: Path, fill: Callable[[Path], None]) -> None:
    """Write the site into a fresh folder beside ``directory`` with ``fill``, then put it in ``directory``'s
    place: the old site goes whole, and a failure leaves the old one as it was."""
    parent = directory.resolve().parent
    fresh = parent / f".{directory.name}.new-{os.getpid()}"
    shutil.rmtree(fresh, ignore_errors=True)
    try:
        fresh.mkdir()
    except OSError as exc:
        raise InputError(f"cannot write in {parent}: {exc.strerror}; give --html a folder you can write") from None
    try:
        fill(fresh)
        (fresh / MARKER).write_text("written by lifelong report --html; the next run replaces this folder whole\n")
        old = parent / f".{directory.name}.old-{os.getpid()}"
        if directory.exists():
            directory.rename(old)
        fresh.rename(directory)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(fresh, ignore_errors=True)


def _definition(spec: TaskSpec) -> dict[str, str]:
    h = pages.h
    combined = {"and": "min" if spec.and_reward == "min" else "mean", "or": "max"}.get(spec.kind)
    rows = {"kind": h(spec.kind if combined is None else
                      f"{spec.kind.upper()}: the {combined} of its constituents' rewards"),
            "robot": h(spec.robot)}
    if spec.constituents:
        rows["constituents"] = ", ".join(f'<a href="{pages.task_href(c)}">{h(c)}</a>' for c in spec.constituent_names)
    if spec.reward:
        rows["reward"] = f"<code>{h(spec.reward)}</code>"
    rows["features"] = h(", ".join(spec.features))
    rows["scaffolded arena"] = h(spec.scaffold_arena.get("name", ""))
    rows["test arena"] = h(spec.test_arena.get("name", ""))
    return rows


def _entries(lib: Library, contents: LibraryContents, scores: Scores) -> list[TaskEntry]:
    from lifelong.tasks import every_builtin_task

    specs = {t.name: t for t in contents.tasks}
    by_task: dict[str, list[SkillInfo]] = {}
    for k in contents.skills:
        by_task.setdefault(k.task, []).append(k)
    builtin = every_builtin_task()
    entries = []
    for name in [*specs, *(n for n in builtin if n not in specs)]:
        spec = specs.get(name) or builtin[name]
        skills = by_task.get(name, [])
        definition = _definition(spec)
        entries.append(TaskEntry(name, spec.kind, spec.and_reward if spec.kind == "and" else "max",
                                 spec.description, spec.robot, list(spec.constituent_names), definition, skills,
                                 contents.measured_kinds.get(name), name not in specs,
                                 scores.best(name, spec.test_arena.get("name", ""), skills)))
    return entries


def _log_folder(skill: SkillInfo, spec: TaskSpec | None, logs: Path | None, page_dir: Path) -> str | None:
    """The training log folder ``train --log-dir`` wrote for the skill's run, if it is under ``logs``."""
    if logs is None or skill.run is None or spec is None or skill.seed is None:
        return None
    hp = skill.hyperparameters
    where = "scaffold" if skill.arena == spec.scaffold_arena.get("name") else "test"
    name = (f"{spec.name}-rep{skill.representation}-{where}-seed{skill.seed}-{skill.run.episodes}x"
            f"{skill.run.steps_per_episode}-n{hp.get('n_steps')}-g{hp.get('gamma', 0):g}")
    folder = logs / name
    if not folder.is_dir():
        return None
    return Path(os.path.relpath(folder.resolve(), page_dir.resolve())).as_posix() + "/"


def _trajectory(lib: Library, entry: TaskEntry, spec: TaskSpec | None, out: Path) -> tuple[str | None, str]:
    """The best skill's path in the task's test arena, as a PNG under ``out`` (its address from a task page),
    or None and why not."""
    if entry.best is None or spec is None:
        return None, ""
    from lifelong.errors import LifelongError

    name = f"trajectory-{pages.slug(entry.name)}.png"
    try:
        arena = spec.arena(scaffolded=False)
        lib.evaluator.trajectory_in(entry.best.skill, spec, arena, out / name, TRAJECTORY_STEPS, 10_000)
    except (LifelongError, ValueError, KeyError) as exc:  # a plugin that is not loaded, a skill of no robot here
        return None, f"No trajectory: {exc}"
    return (f"../img/{name}", f"Skill {entry.best.skill}, the best skill of {entry.name}, in {arena.name} from seed "
            f"10,000's start for {TRAJECTORY_STEPS:,} steps (navy: its path from the marked start; red: the robot "
            "where it ended; blue: the blue robot).")


def _children(skills: list[SkillInfo]) -> dict[int, list[tuple[int, str]]]:
    out: dict[int, list[tuple[int, str]]] = {}
    for k in skills:
        for p in k.parents:
            out.setdefault(p.skill, []).append((k.id, p.role))
    return out


def _experiment_files(stored: StoredExperiment, directory: Path, root: str, generated: str,
                      page_name: str) -> None:
    """An experiment's page (``page_name``), its figures (``img/``) and its JSON, into ``directory``."""
    import lifelong.experiments as experiments

    caption, header, rows = experiments.table(stored.result)
    img = directory / "img"
    figures = experiments.figures(stored.result, img)
    (directory / page_name).write_text(pages.experiment_page(
        stored, caption, header, rows, [f"img/{f.name}" for f in figures], generated, root))
    (directory / f"{pages.slug(stored.name)}.json").write_text(json.dumps(stored.result))


def write_site(lib: Library, directory: str | Path, trajectories: bool = True, logs: str | Path | None = None
               ) -> Site:
    """Write the library's site to ``directory`` (replacing the site there); ``trajectories=False`` skips the
    best skills' pictures, the one part that runs the simulator; ``logs``: the ``train --log-dir`` folder, so that
    skill pages link their training logs."""
    start = time.perf_counter()
    directory = site_folder(directory)
    logs = Path(logs) if logs is not None else None
    contents = lib.store.contents()
    scores = Scores(contents)
    entries = _entries(lib, contents, scores)
    specs = {t.name: t for t in contents.tasks}
    every = {k.id: k for k in contents.skills}
    generated = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    drawn = 0

    def fill(root: Path) -> None:
        nonlocal drawn
        for folder in ("tasks", "skills", "experiments", "img"):
            (root / folder).mkdir()
        shutil.copyfile(STYLE, root / "style.css")
        library = lib.store.engine.url.render_as_string(hide_password=True)
        (root / "index.html").write_text(pages.index_page(entries, contents.experiments, library, generated))
        for entry in entries:
            picture, note = _trajectory(lib, entry, specs.get(entry.name), root / "img") if trajectories else (
                None, "")
            drawn += picture is not None
            (root / "tasks" / f"{pages.slug(entry.name)}.html").write_text(pages.task_page(
                entry, every, contents.baselines, scores, picture, note, generated))
        children = _children(contents.skills)
        for k in contents.skills:
            log = _log_folder(k, specs.get(k.task), logs, directory / "skills")
            (root / "skills" / f"{k.id}.html").write_text(pages.skill_page(k, every, children, scores, log,
                                                                          generated))
        for stored in contents.experiments:
            _experiment_files(stored, root / "experiments", "../", generated, f"{pages.slug(stored.name)}.html")

    _swap(directory, fill)
    return Site(str(directory), 1 + len(entries) + len(contents.skills) + len(contents.experiments), len(entries),
                len(contents.skills), len(contents.experiments), drawn, time.perf_counter() - start)


def write_experiment_site(result: dict, name: str, directory: str | Path) -> Path:
    """One experiment's page as a site of its own (``experiment ... --html DIR``): ``DIR/index.html``, its
    figures and its JSON."""
    directory = site_folder(directory)
    stored = StoredExperiment(name, result["experiment"], result, datetime.now(UTC).isoformat())
    generated = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")

    def fill(root: Path) -> None:
        shutil.copyfile(STYLE, root / "style.css")
        _experiment_files(stored, root, "", generated, "index.html")

    _swap(directory, fill)
    return directory / "index.html"
