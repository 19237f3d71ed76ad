"""The import graph stays one-way: the world (``lifelong.arenas``) and the knowledge base (``lifelong.skills_db``)
import nothing of the library's other modules or of the CLI but the numerics below them (``lifelong.numerics``,
which imports nothing of ours), the composition package imports registry ←
weights ← merge, value, and no module of ours takes part in an import cycle."""

from __future__ import annotations

import ast
from pathlib import Path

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


def imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The modules of ours that ``path`` imports at module level (not under TYPE_CHECKING, not in functions)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        for sub in ([node] if not isinstance(node, ast.If | ast.Try) else ast.walk(node)):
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


def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imports(path, name, set(found)) for name, path in found.items()}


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


def test_no_module_of_ours_is_in_an_import_cycle():
    g = graph()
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
