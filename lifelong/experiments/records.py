"""Results kept as data: an experiment's ``--json``, with the command that made it, the commit, the date, the
machine, the wall time and the sha256 of every skill it stored, in ``docs/results/NAME.json``. The tables of
docs/results.md are generated from these files, between ``<!-- result: NAME -->`` and ``<!-- end result -->``,
as docs/cli.md is from ``--help``; ``lifelong results check`` reruns each command into a scratch knowledge base
and compares every step count, score and skill hash with the stored one, exactly.
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from lifelong.errors import InputError, LifelongError

RESULTS = Path("docs/results")
DOC = Path("docs/results.md")
VOLATILE = frozenset({"wall_time_s", "skills", "skill"})
"""Keys of a result whose values differ from run to run by nature, left out of the comparison: how long it took,
and skill ids, which a knowledge base assigns in the order runs finish (a process pool's order). The skills
themselves are compared by their run tags' sha256 (the record's own ``skills``)."""
BLOCK = re.compile(r"<!-- result: (?P<name>[\w.-]+) -->\n.*?<!-- end result -->", re.S)


@dataclass(frozen=True)
class ResultRecord:
    """One stored result and how it was made."""

    name: str
    command: list[str]
    """The ``lifelong`` arguments (global options first) without ``--db``, ``--figures`` and ``--json``, which
    a rerun adds: ``["experiment", "stream", "--scale", "quick"]``. Relative paths are the repository's."""
    commit: str
    date: str
    machine: str
    wall_time_s: float
    skills: dict[str, str]
    """Every skill the run stored, by run tag (``skill N`` where it has none): its actor's sha256."""
    result: dict

    def to_dict(self) -> dict:
        return asdict(self)


def path_of(name: str, folder: Path = RESULTS) -> Path:
    return folder / f"{name}.json"


def load(name: str, folder: Path = RESULTS) -> ResultRecord:
    path = path_of(name, folder)
    try:
        data = json.loads(path.read_text())
        return ResultRecord(**data)
    except FileNotFoundError:
        known = ", ".join(sorted(p.stem for p in folder.glob("*.json"))) or "none"
        raise InputError(f"no stored result {name!r} in {folder} (stored: {known})") from None
    except (ValueError, TypeError) as exc:
        raise InputError(f"{path} is not a stored result ({exc})") from None


def stored_names(folder: Path = RESULTS) -> list[str]:
    return sorted(p.stem for p in folder.glob("*.json"))


def save(record: ResultRecord, folder: Path = RESULTS) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = path_of(record.name, folder)
    path.write_text(json.dumps(record.to_dict(), indent=1, sort_keys=True) + "\n")
    return path


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (out.stdout.strip() or "unknown") + ("+changes" if dirty else "")


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores"


def rerun(name: str, command: list[str]) -> ResultRecord:
    """Run ``lifelong --db SCRATCH COMMAND --json`` (figures into the scratch folder too) in a process of its
    own, from this folder, and keep what it printed and stored."""
    if "experiment" not in command:
        raise InputError(f"a stored result's command is a `lifelong experiment ...`; got {' '.join(command)}")
    for flag in ("--db", "--json", "--figures"):
        if flag in command:
            raise InputError(f"{name}: {flag} is the rerun's own (a scratch knowledge base, its JSON); leave it out")
    from lifelong import Library

    with tempfile.TemporaryDirectory(prefix="lifelong-results-") as scratch:
        db = str(Path(scratch) / "kb.db")
        env = os.environ | {"PYTHONPATH": os.pathsep.join(filter(None, [os.getcwd(), os.environ.get("PYTHONPATH")]))}
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "lifelong", "--db", db, *command, "--json", "--figures",
                               str(Path(scratch) / "figures")], capture_output=True, text=True, env=env)
        wall = time.perf_counter() - start
        if done.returncode != 0:
            raise LifelongError(f"{name}: `lifelong {' '.join(command)}` failed (exit {done.returncode}): "
                                + (done.stderr.strip().splitlines() or ["no message"])[-1])
        result = json.loads(done.stdout.strip().splitlines()[-1])
        with Library(db) as lib:
            contents = lib.store.contents()
        skills = {k.tag or f"skill {k.id}": k.actor_sha256 for k in contents.skills}
    return ResultRecord(name, list(command), _commit(), datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"), _machine(),
                        round(wall, 1), skills, result)


def _flat(value, path: str = "", skip: bool = True) -> Iterator[tuple[str, object]]:
    """Every leaf of ``value`` by its path; with ``skip``, the :data:`VOLATILE` keys left out."""
    if isinstance(value, dict):
        for key in sorted(value):
            if not (skip and key in VOLATILE):
                yield from _flat(value[key], f"{path}.{key}" if path else str(key), skip)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _flat(item, f"{path}[{i}]", skip)
    else:
        yield path, value


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b and type(a) is type(b)


def differences(stored: ResultRecord, fresh: ResultRecord) -> list[str]:
    """Every value that differs, one line each: ``result.rows[2].steps.library: stored 4992, now 5120``."""
    out = []
    for part in ("result", "skills"):
        old, new = dict(_flat(getattr(stored, part), part, part == "result")), dict(
            _flat(getattr(fresh, part), part, part == "result"))
        for key in sorted(old.keys() | new.keys()):
            if key not in new:
                out.append(f"{key}: stored {old[key]!r}, now missing")
            elif key not in old:
                out.append(f"{key}: not stored, now {new[key]!r}")
            elif not _same(old[key], new[key]):
                out.append(f"{key}: stored {old[key]!r}, now {new[key]!r}")
    return out


def block(record: ResultRecord) -> str:
    """The docs' block of a stored result: its table (as ``--markdown`` writes it) and where it comes from."""
    from lifelong.experiments import markdown

    table = markdown(record.result).strip()
    return (f"<!-- result: {record.name} -->\n{table}\n\n*`lifelong {' '.join(record.command)}`: {record.date}, "
            f"{record.machine}, {record.wall_time_s:,.0f} s (the commit is in its data). Data: "
            f"[results/{record.name}.json](results/{record.name}.json); `lifelong results check {record.name}` "
            "reruns it.*\n<!-- end result -->")


def rendered(text: str, records: Iterable[ResultRecord]) -> str:
    """``text`` with each result block rewritten from its record (a block whose record is missing is kept)."""
    by_name = {r.name: r for r in records}
    return BLOCK.sub(lambda m: block(by_name[m["name"]]) if m["name"] in by_name else m[0], text)


def blocks_in(text: str) -> list[str]:
    return [m["name"] for m in BLOCK.finditer(text)]
