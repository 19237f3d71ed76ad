"""The tasks a library knows: its stored ones and the paper's, which every library has, and the identity rule
that two ANDs (or two ORs) of the same set of primitives are one task."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path

from lifelong.arenas.robot_files import EPUCK
from lifelong.errors import InputError
from lifelong.rooms.store import Store
from lifelong.rooms.views import TaskInfo, TaskView
from lifelong.tasks import (
    TaskSpec,
    builtin_tasks,
    compound,
    constituent_names,
    every_builtin_task,
    primitive,
    task_from_file,
)


class Catalog:
    """Task lookup and storage over one knowledge base."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def add(self, spec: TaskSpec, exist_ok: bool = False) -> TaskSpec:
        """Store a task; a compound's constituents must already be known. An AND's (an OR's) identity is its set
        of primitives, so a second AND (OR) of the same set is refused, naming the first. With ``exist_ok``, a task
        already stored with this very definition is returned as it is (a script can run twice); one stored
        under the name with another definition is still refused."""
        if exist_ok:
            stored = self.store.find_task(spec.name)
            if stored == spec:
                return stored
            if stored is not None:
                raise InputError(f"a task named {spec.name!r} is already stored with another definition; choose "
                                 "another name")
        if spec.compound:
            same = self.same_set(spec)
            if same:
                raise InputError(f"task {spec.name} would be {f' {spec.connective} '.join(spec.constituent_names)}, "
                                 f"which is task {same} already; use {same}")
            for part in spec.constituents:
                self.stored(part)
        self.store.add_task(spec)
        return spec

    def define(self, name: str, constituents: Sequence[str] = (), reward: str | None = None,
               features: Sequence[str] = (), arena: str | None = None, description: str = "",
               from_file: str | Path | None = None, test_arena: str | None = None,
               alternatives: Sequence[str] = (), and_reward: str = "mean") -> TaskSpec:
        """Store the task ``lifelong add-task`` describes: a task file, an AND of ``constituents``, an OR of
        ``alternatives``, or a primitive (``reward``, ``features`` and ``arena`` all given); ``test_arena`` is
        where it is tested (default Test_Arena_4); ``and_reward`` an AND's reward, its constituents' mean or min."""
        tested = {} if test_arena is None else {"test_arena": test_arena}
        if and_reward != "mean" and not constituents:
            raise InputError("--and-reward is an AND's: give --and twice with it (a task file says and_reward)")
        if constituents and alternatives:
            raise InputError("a task is an AND or an OR: give --and or --or, not both (define the other as a task "
                             "of its own)")
        if from_file is not None and test_arena is not None:
            raise InputError("a task file names its own test_arena; give --test-arena or --from-file, not both")
        if from_file is not None:
            spec = task_from_file(from_file, self.task)
            if spec.name != name:
                raise InputError(f"{from_file}: name is {spec.name!r} but the command names {name!r}")
        elif constituents or alternatives:
            kind, names = ("and", constituents) if constituents else ("or", alternatives)
            spec = compound(kind, name, [self.task(t) for t in constituent_names(name, names, kind)], arena,
                            description, **tested, and_reward=and_reward)
        elif reward and features and arena:
            spec = primitive(name, reward, list(features), arena, description=description, **tested)
        else:
            raise InputError("a primitive needs --reward module:function, --features and --arena "
                             "(or give --and twice for an AND task, --or twice for an OR task)")
        return self.add(spec)

    def same_set(self, spec: TaskSpec) -> str | None:
        """The known compound of ``spec``'s kind (AND or OR) and reward, other than ``spec``, of the same set of
        constituents. The paper's compounds count too, where this library's tasks of their constituents' names are
        theirs."""
        stored = {t.name: t for t in self.store.tasks()}
        builtin = [t for t in builtin_tasks().values() if t.compound and t.name not in stored
                   and all(stored.get(c.name, c) == c for c in t.constituents)]
        return next((t.name for t in (*builtin, *stored.values()) if t.kind == spec.kind and t.name != spec.name
                     and t.and_reward == spec.and_reward
                     and set(t.constituent_names) == set(spec.constituent_names)), None)

    def add_file(self, path: str | Path, exist_ok: bool = False) -> TaskSpec:
        """Store the task a task file defines; an AND's constituents are looked up here."""
        return self.add(task_from_file(path, self.task), exist_ok=exist_ok)

    def add_builtin(self, robot: str = EPUCK) -> list[str]:
        """Add whichever of the paper's p1-p3 and C1-C4 are missing (``robot="turtlebot3-burger"``: the Burger's
        b1-b6 and B1-B7). Coordinators sharing a knowledge base may do this at once: a task another one stored
        meanwhile is taken as it is (if it is the built-in one)."""
        added = []
        for name, spec in builtin_tasks(robot).items():
            if self.store.find_task(name) is not None:
                continue
            try:
                self.add(spec)
                added.append(name)
            except InputError:
                if self.store.find_task(name) != spec:  # not a concurrent store of the same task: a real refusal
                    raise
        return added

    def task(self, name: str) -> TaskSpec:
        """The task ``name``. The paper's tasks (p1-p3, C1-C4) are there in every library: the first run or
        compound that needs one in a library without it stores the missing ones, so ``lifelong train p1`` works
        on a fresh database (looking one up writes nothing)."""
        spec = self.store.find_task(name)
        if spec is not None:
            return spec
        builtin = every_builtin_task()
        if name in builtin:
            return builtin[name]
        names = [*(t.name for t in self.store.tasks()), *builtin]
        close = difflib.get_close_matches(name, names, n=3)
        hint = f"did you mean {', '.join(close)}?" if close else f"known tasks: {', '.join(dict.fromkeys(names))}"
        raise InputError(f"no task named {name!r}; {hint}")

    def report(self, builtin: bool = False) -> list[TaskView]:
        """The stored tasks with their skills; with ``builtin``, then the built-in tasks not stored yet (every
        library has them: the first run of one stores it), marked ``builtin``."""
        stored = self.store.report()
        if not builtin:
            return stored
        have = {t.name for t in stored}
        return [*stored, *(TaskView(t.name, t.kind, t.description, list(t.constituent_names), [], builtin=True)
                           for t in every_builtin_task().values() if t.name not in have)]

    def stored(self, spec: TaskSpec) -> TaskSpec:
        """``spec``, making sure the knowledge base holds it (a paper task used for the first time)."""
        if spec.name in every_builtin_task() and self.store.find_task(spec.name) is None:
            self.add_builtin(spec.robot)
        return spec

    def info(self, name: str) -> TaskInfo:
        """A task's definition (arenas by name) and a line per skill."""
        spec = self.task(name)
        view = next((t for t in self.store.report() if t.name == spec.name), None)
        return TaskInfo(spec.name, spec.kind, spec.description, spec.reward, list(spec.features),
                        spec.scaffold_arena["name"], spec.test_arena["name"], list(spec.constituent_names),
                        view.skills if view else [], view.measured_kind if view else None)

    def skill(self, reference: str | int) -> int:
        """The skill a reference names: an id, an experiment's run tag, or a task name (its newest skill)."""
        found = self.store.skill_reference(reference)
        if found is not None:
            return found
        found = self.store.latest_skill_id(self.task(str(reference)).name)
        if found is None:
            raise InputError(f"task {reference} has no skill yet: train or compose one first")
        return found

    def tasks(self) -> list[TaskSpec]:
        """The stored tasks."""
        return self.store.tasks()
