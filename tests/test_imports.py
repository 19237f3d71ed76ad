"""The import graph stays one-way: the world (``lifelong.arenas``) and the knowledge base (``lifelong.skills_db``)
import nothing of the library's other modules or of the CLI but the numerics below them (``lifelong.numerics``,
which imports nothing of ours), the composition package imports registry ←
weights ← merge, value, and no module of ours takes part in an import cycle."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"lifelong": ROOT / "lifelong", "lifelong.arenas": ROOT / "arenas", "lifelong.skills_db": ROOT / "skills_db",
            "lifelong.cli": ROOT / "cli"}


def modules() -> dict[str, Path]:
    found = {}
    for package, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            name = ".".join((package, *parts)).removesuffix(".__init__")
            found[name] = path
    return found


def imports(path: Path, name: str, known: set[str], functions: bool = False) -> set[str]:
    """The modules of ours that ``path`` imports at module level, and with ``functions`` inside functions too
    (never under TYPE_CHECKING: those lines never run)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    typing_only = {id(sub) for node in ast.walk(tree)
                   if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
                   for sub in ast.walk(node)}
    if functions:
        nodes = [n for n in ast.walk(tree) if id(n) not in typing_only]
    else:
        nodes = [sub for node in tree.body if id(node) not in typing_only
                 for sub in ([node] if not isinstance(node, ast.If | ast.Try) else ast.walk(node))]
    out = set()
    for sub in nodes:
        if isinstance(sub, ast.Import):
            out |= {a.name for a in sub.names}
        elif isinstance(sub, ast.ImportFrom):
            base = sub.module or ""
            if sub.level:  # relative: from the package, up level - 1
                up = package.split(".")[:len(package.split(".")) - sub.level + 1]
                base = ".".join(up + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{a.name}" for a in sub.names}
    return {m for m in out if m in known and m != name}


def graph(functions: bool = False) -> dict[str, set[str]]:
    found = modules()
    return {name: imports(path, name, set(found), functions) for name, path in found.items()}


def test_the_world_and_the_knowledge_base_import_nothing_of_the_library():
    below = ("lifelong.arenas", "lifelong.skills_db", "lifelong.numerics")
    for name, deps in graph().items():
        if name.startswith("lifelong.numerics"):
            outside = {d for d in deps if not d.startswith("lifelong.numerics")}
            assert not outside, f"{name} imports {sorted(outside)}"
        if name.startswith(("lifelong.arenas", "lifelong.skills_db")):
            outside = {d for d in deps if not d.startswith(below)}
            assert not outside, f"{name} imports {sorted(outside)}"


def test_the_composition_package_imports_one_way():
    order = ["lifelong.composition.registry", "lifelong.composition.weights", "lifelong.composition.merge",
             "lifelong.composition.value"]
    g = graph()
    for i, name in enumerate(order):
        later = {d for d in g[name] if d in order[i:]}
        assert not later, f"{name} imports {sorted(later)}, which come after it"


@pytest.mark.parametrize("functions", [False, True], ids=["module level", "function level too"])
def test_no_module_of_ours_is_in_an_import_cycle(functions):
    g = graph(functions)
    # a package's __init__ re-exporting its submodules is not a cycle: a submodule importing its parent
    # package only reaches names the parent already holds, so edges to a parent package are left out
    edges = {n: {d for d in deps if not n.startswith(d + ".")} for n, deps in g.items()}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for dep in sorted(edges[node]):
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(dep):] + [dep]))
            if dep not in state:
                visit(dep)
        path.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node)


LAYERS = [
    ("lifelong.numerics",),
    ("lifelong.arenas", "lifelong.skills_db"),
    ("lifelong.errors",),
    ("lifelong.profiles", "lifelong.data", "lifelong.agents", "lifelong.composition", "lifelong.rewards",
     "lifelong.representation", "lifelong.tasks", "lifelong.plugins", "lifelong.paths", "lifelong.measure",
     "lifelong.rooms.views", "lifelong.tools.plots"),
    ("lifelong.rooms", "lifelong.library"),
    ("lifelong.experiments", "lifelong.tools"),
    ("lifelong.cli",),
]
"""The layers, lowest first: a module imports (at any level, in functions too) only its own layer's and lower
ones'. The package root (``lifelong``, its lazy names) and ``lifelong.__main__`` stand outside. Two modules sit
below their packages: the rooms' typed records (views), which the measures return, and the figures (plots),
which the evaluator room draws; neither imports anything above the world."""


def _layer(name: str) -> int | None:
    return next((i for i, layer in enumerate(LAYERS) for p in layer if name == p or name.startswith(p + ".")), None)


def test_every_module_imports_only_its_layer_and_lower_ones():
    upward = []
    for name, deps in graph(functions=True).items():
        mine = _layer(name)
        if mine is None:
            assert name in ("lifelong", "lifelong.__main__"), f"{name} is in no layer of LAYERS: give it one"
            continue
        # ``from lifelong.tools import plots`` runs the package's __init__ too; the submodule is what is used
        used = {d for d in deps if not any(e.startswith(d + ".") for e in deps)}
        upward += [f"{name} (layer {mine}) imports {d} (layer {_layer(d)})" for d in sorted(used)
                   if _layer(d) is not None and _layer(d) > mine]
    assert not upward, "\n".join(upward)


def test_the_package_root_holds_few_modules():
    root = sorted(p.stem for p in (ROOT / "lifelong").glob("*.py"))
    assert len(root) <= 10, f"lifelong/ holds {len(root)} modules at its root ({', '.join(root)}): put new ones in " \
                            "the package for what they hold"


_NAMES = r"""(\bEPUCK\b|\bBURGER\b|['"]e-puck['"]|['"]turtlebot3-burger['"])"""
ROBOT_NAMES = re.compile(rf"(==|!=)\s*{_NAMES}|{_NAMES}\s*(==|!=)|\bin\s*[(\[{{]\s*(None\s*,\s*)?{_NAMES}")


def test_no_module_outside_the_profiles_and_the_simulator_compares_a_robots_name():
    """What differs by robot is asked of its profile (lifelong.profiles) or of its robot file; the simulator
    (lifelong.arenas) alone picks the e-puck's own kernels, by name, in RobotSpec.epuck_world."""
    found = []
    for name, path in modules().items():
        if name.startswith(("lifelong.profiles", "lifelong.arenas")):
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if ROBOT_NAMES.search(line.split("#")[0]):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not found, "\n".join(found)
