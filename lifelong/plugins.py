"""Plugins: modules a user names, imported so that they register rewards (``lifelong.register_reward``) before
a command runs. The CLI loads them from ``--plugin MODULE`` (repeatable) and ``$LIFELONG_PLUGINS``
(comma-separated); packages can also declare rewards under the ``lifelong.rewards`` entry-point group. A
reference read from a database is never imported on its own: only what the user names is."""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterable

from lifelong.errors import InputError, raised

ENVIRONMENT = "LIFELONG_PLUGINS"


def plugin_names(flags: Iterable[str] = ()) -> list[str]:
    """The modules named by ``--plugin`` flags and ``$LIFELONG_PLUGINS``, each once, in that order."""
    names = [*flags, *os.environ.get(ENVIRONMENT, "").split(",")]
    return list(dict.fromkeys(n.strip() for n in names if n.strip()))


def load_plugins(names: Iterable[str]) -> list[str]:
    """Import each module; a module that does not exist or raises on import is bad input, its traceback
    summarised in one line (where it raised, and what)."""
    loaded = []
    for name in names:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
                raise InputError(f"plugin {name!r} not found: install the package that provides it, or put its "
                                 "folder on PYTHONPATH") from None
            raise InputError(f"plugin {name!r} raised {raised(exc)}") from None
        except Exception as exc:  # a plugin is user code: whatever it raises is reported, not a traceback
            raise InputError(f"plugin {name!r} raised {raised(exc)}") from None
        loaded.append(name)
    if loaded:
        check_registered_sensors()
    return loaded


def check_registered_sensors(robots: int = 2) -> None:
    """Run every registered sensor on a fresh world of ``robots`` e-pucks, once the plugins are loaded: a
    plugin's sensor passes ``register_sensor``'s own probe world and may still fail on the next, and this names
    it before a command opens (or creates) a knowledge base. A process without plugins skips it: the
    built-in sensors' tests run them, and a world's first build loads numba's sensor kernels (about a second,
    which ``lifelong report`` does not otherwise need)."""
    from lifelong.arenas import Readings

    try:
        Readings.probe(robots)
    except Exception as exc:  # a plugin is user code: whatever its sensor raises is reported, not a traceback
        raise InputError(f"a registered sensor failed on a world of {robots} robots: {raised(exc)}") from None

