"""The stream and limit files that ship with the package, so that `experiment stream` and `experiment limit`
run on a wheel install with no file of the user's (``--stream paper``, or nothing)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from lifelong.errors import InputError

BUILT_IN = {"stream": ("paper", "stream"), "limit": ("p1-p3", "limit")}
"""Each experiment's default built-in file and the suffix its built-in files carry (``paper.stream.toml``)."""


def built_in_names(experiment: str) -> list[str]:
    """The built-in files of ``experiment`` (``stream`` or ``limit``), by name."""
    suffix = f".{BUILT_IN[experiment][1]}.toml"
    return sorted(p.name.removesuffix(suffix) for p in resources.files("lifelong.data").iterdir()
                  if p.name.endswith(suffix))


def experiment_file(experiment: str, given: str | Path | None) -> Path:
    """The file an experiment reads: the user's path, else a built-in one by name, else the default built-in."""
    default, kind = BUILT_IN[experiment]
    if given is not None and (str(given).endswith(".toml") or Path(given).exists()):
        return Path(given)
    name = default if given is None else str(given)
    if name not in built_in_names(experiment):
        raise InputError(f"no {kind} file {name!r}: give a path to a .toml file or a built-in name "
                         f"({', '.join(built_in_names(experiment))})")
    return Path(str(resources.files("lifelong.data").joinpath(f"{name}.{kind}.toml")))
