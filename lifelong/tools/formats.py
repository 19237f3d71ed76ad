"""docs/formats.md, generated from the pydantic models that read each file, so that it cannot drift from them:
``python -m lifelong.tools.formats docs/formats.md`` rewrites it, and a test fails when the file and the models
disagree. A key's description is its attribute docstring in the model (or the model's own docstring for a
table), its type and default are the model's.
"""

from __future__ import annotations

import ast
import inspect
import re
import sys
import textwrap
import types
import typing
from functools import cache
from importlib import resources
from pathlib import Path

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from lifelong.arenas.robot_files import RobotSpec
from lifelong.arenas.spec import ArenaSpec
from lifelong.experiments.limit import LimitFile
from lifelong.experiments.stream import StreamFile
from lifelong.profiles import Profile
from lifelong.tasks import TaskFile

HEADER = """# File formats

Every file a user writes is TOML, read by a pydantic model that refuses unknown keys and wrong types with the
file and the key named (exit 2). This page is generated from those models
(`python -m lifelong.tools.formats docs/formats.md`; a test fails when it drifts): each key with its type, its
default ("required" where it has none) and what it means. Lengths are metres, angles radians, speeds m/s and
rad/s, times seconds, unless a key says otherwise.
"""

SECTIONS = [
    ("Arena files", ArenaSpec, "lifelong.arenas.data", "Test_Arena_1.toml",
     "`lifelong add-task --arena FILE.toml`, `lifelong.register_arena(path)`, a task file's `arena`; the built-in "
     "ones are in `arenas/data/`."),
    ("Task files", TaskFile, "lifelong.data", "kinds/O1.toml",
     "`lifelong add-task NAME --from-file FILE.toml`; `lifelong/data/kinds/` holds sixteen."),
    ("Stream files", StreamFile, "lifelong.data", "paper.stream.toml",
     "`lifelong experiment stream --stream FILE.toml`."),
    ("Limit files", LimitFile, "lifelong.data", "p1-p3.limit.toml",
     "`lifelong experiment limit --limit-file FILE.toml`."),
    ("Robot files", RobotSpec, "lifelong.arenas.data.robots", "turtlebot3-burger.toml",
     "`lifelong.register_robot(path)`; an arena's `robot` names one (docs/extending.md, \"A robot of your own\")."),
    ("Robot profiles", Profile, "lifelong.profiles.data", "e-puck.toml",
     "`lifelong.register_profile(path)`, for a robot registered with `lifelong.register_robot`; the built-in "
     "ones are in `lifelong/profiles/data/`."),
]


@cache
def _docstrings(model: type) -> dict[str, str]:
    """Field name -> the docstring written under it in ``model``'s class body (and its bases')."""
    found: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or cls is BaseModel:
            continue
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
        except (OSError, TypeError, IndexError):
            continue
        for node, after in zip(body, [*body[1:], None]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr)
                    and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)):
                found[node.target.id] = _plain(after.value.value)
    return found


def _plain(doc: str) -> str:
    """A docstring as one Markdown line: Sphinx roles and double backquotes made plain code."""
    return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", " ".join(doc.split())).replace("``", "`")


def _models(annotation) -> list[type[BaseModel]]:
    """The models a field's annotation holds (a table, a list of tables, a choice of tables)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models(arg)]


def _type(annotation) -> str:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type(args[0])
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return f"table ({annotation.__name__})"
    if origin is typing.Literal:
        return " or ".join(f'`"{a}"`' if isinstance(a, str) else f"`{a}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        kept = [a for a in args if a is not type(None)]
        shown = " or ".join(dict.fromkeys(_type(a) for a in kept))
        return shown if len(kept) == len(args) else f"{shown} (optional)"
    if origin in (tuple, list):
        if origin is tuple and args and args[-1] is not Ellipsis:
            return "[" + ", ".join(_type(a) for a in args) + "]"
        tables = _models(args[0]) if args else []
        if tables:
            return f"array of tables ({', '.join(m.__name__ for m in tables)})"
        return f"array of {_type(args[0]) if args else 'values'}"
    names = {str: "string", int: "integer", float: "number", bool: "boolean", dict: "table"}
    if annotation in names:
        return names[annotation]
    return getattr(annotation, "__name__", str(annotation))


def _default(field) -> str:
    if field.default is PydanticUndefined and field.default_factory is None:
        return "required"
    value = field.default_factory() if field.default_factory is not None else field.default
    if value is None:
        return "none"
    if isinstance(value, BaseModel):  # a table that may be left out: its own table says each key's default
        return "its keys' defaults"
    if isinstance(value, tuple):
        value = list(value)
    return f"`{value!r}`".replace("'", '"') if value not in ("", [], ()) else "empty"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def model_table(model: type[BaseModel], seen: set[type] | None = None) -> list[str]:
    """A Markdown table of ``model``'s keys, then one for each table it holds (each model once)."""
    seen = set() if seen is None else seen
    seen.add(model)
    docs = _docstrings(model)
    doc = _plain(model.__doc__ or "")
    lines = [f"**{model.__name__}**" + (f": {doc}" if doc else ""), "", "| key | type | default | what |",
             "| --- | --- | --- | --- |"]
    nested: list[type[BaseModel]] = []
    for name, field in model.model_fields.items():
        key = field.alias or name
        lines.append(f"| `{key}` | {_cell(_type(field.annotation))} | {_cell(_default(field))} | "
                     f"{_cell(docs.get(name, ''))} |")
        nested += [m for m in _models(field.annotation) if m not in seen and m not in nested]
    lines.append("")
    for sub in nested:
        if sub not in seen:
            lines += model_table(sub, seen)
    return lines


def render() -> str:
    out = [HEADER]
    for title, model, package, example, where in SECTIONS:
        text = resources.files(package).joinpath(example).read_text().strip()
        out += [f"## {title}", "", f"Read by `{model.__module__}.{model.__name__}`; used by {where}", "",
                *model_table(model), f"Example (`{example}`, shipped with the package):", "", "```toml", text,
                "```", ""]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str]) -> None:
    if len(argv) != 1:
        raise SystemExit("usage: python -m lifelong.tools.formats docs/formats.md")
    Path(argv[0]).write_text(render())
    print(f"wrote {argv[0]}")


if __name__ == "__main__":
    main(sys.argv[1:])
