"""Files and folders a command writes, checked before any work starts: a long run should not train for
minutes and then fail on a path that was never writable. Each check raises :class:`InputError` naming the fix."""

from __future__ import annotations

from pathlib import Path

from lifelong.errors import InputError


def _blocking_file(path: Path) -> Path | None:
    """The first existing ancestor of ``path`` that is a file, not a folder (it cannot hold ``path``)."""
    for parent in path.parents:
        if parent.exists():
            return None if parent.is_dir() else parent
    return None


def output_file(path: str | Path, what: str = "file", suffix: str | None = None) -> Path:
    """``path`` as a file to write (its folder is made on writing): not a folder, not under a file, and ending
    in ``suffix`` where one is required (``.png``)."""
    path = Path(path)
    if path.is_dir():
        example = path / f"{what.replace(' ', '_')}{suffix or '.md'}"
        raise InputError(f"{path} is a folder: give the {what}'s file name, e.g. {example}")
    blocker = _blocking_file(path)
    if blocker is not None:
        raise InputError(f"cannot write {path}: {blocker} is a file, not a folder")
    if suffix is not None and path.suffix.lower() != suffix:
        raise InputError(f"{path}: the {what} is written as {suffix[1:].upper()}; give a file name ending in {suffix}")
    return path


def png_file(path: str | Path) -> Path:
    """A figure's path (``--out``, ``--figure``): a ``.png`` file."""
    return output_file(path, "figure", ".png")


def output_folder(path: str | Path, what: str = "output") -> Path:
    """``path`` as a folder to write into (made if missing): not a file, not under one."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path} is a file: give a folder for the {what}")
    blocker = _blocking_file(path)
    if blocker is not None:
        raise InputError(f"cannot make the folder {path}: {blocker} is a file, not a folder")
    return path
