"""Reading the world's TOML files (arenas, robots): one place for what a bad file is told, so that every kind
of file names itself, its field and its problem the same way."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TypeVar

from lifelong.arenas.errors import ArenaError
from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of the ``what`` file (``arena``, ``robot``) at ``path``, or an :class:`ArenaError` saying
    why not."""
    if not path.is_file():
        raise ArenaError(f"{path}: no such {what} file")
    try:
        return path.read_text()
    except UnicodeDecodeError:
        raise ArenaError(f"{path}: not an {what} file (it is not UTF-8 text; an {what} is a TOML file)"
                         if what[0] in "aeiou" else
                         f"{path}: not a {what} file (it is not UTF-8 text; a {what} is a TOML file)") from None
    except OSError as exc:
        raise ArenaError(f"{path}: cannot read this {what} file ({exc.strerror or type(exc).__name__})") from None


def parse_toml(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ArenaError(f"{source}: not valid TOML: {exc}") from None


def validated(model: type[M], data: dict, source: str, tags: frozenset[str] = frozenset(),
              tag_field: str | None = None) -> M:
    """``data`` as ``model``, or one :class:`ArenaError` naming ``source`` and every problem as ``field:
    message``. ``tags`` are a discriminated union's tags, left out of the field names; with ``tag_field``, an
    unknown tag is said as ``unknown type 'x'``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # a list whose items failed is also reported as too short (pydantic drops the failed items): say the why
        errors = [e for e in errors if not (e["type"] == "too_short" and any(
            len(o["loc"]) > len(e["loc"]) and o["loc"][:len(e["loc"])] == e["loc"] for o in errors))]
        problems = "; ".join(_problem(err, tags, tag_field) for err in errors)
        raise ArenaError(f"{source}: {problems}") from None


def _problem(err: dict, tags: frozenset[str], tag_field: str | None) -> str:
    """One validation error as ``field: message``; a whole-model check's message names its field itself."""
    where = ".".join(str(p) for p in err["loc"] if str(p) not in tags)
    message = err["msg"].removeprefix("Value error, ")
    if tag_field is not None and err["type"] == "union_tag_invalid" and isinstance(err.get("input"), dict):
        given = err["input"].get(tag_field, err["input"].get("kind"))
        message = f"unknown type {given!r}: " + message.split(": ", 1)[-1]
    return f"{where}: {message}" if where else message
