"""cavis's own imports point down a house of layers and make no cycle (issue 29).

The import graph is read from the source, not from ``sys.modules``: an AST
walk over every module under ``cavis/`` takes each ``import`` and ``from ...
import`` statement, at module level and inside functions alike, resolves
relative imports, and resolves ``from pkg import name`` to the submodule
``pkg.name`` where there is one. A package's ``__init__`` importing its own
submodules is fine (that is how a package offers its names); a submodule
importing its parent package is an import of the parent's ``__init__``.
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pytest

import cavis

ROOT = Path(cavis.__file__).parent

#: the layers, bottom first: each is (name, its modules); an entry names a
#: module, or a package and every module below it (the root ``cavis`` names its
#: ``__init__`` alone). A module may import its own layer and the layers below.
LAYERS = (
    (
        "errors, limits and plain utilities",
        (
            "cavis",
            "cavis.errors",
            "cavis.limits",
            "cavis.interrupt",
            "cavis.atomic",
            "cavis.lock",
            "cavis.gl",
            "cavis.glenums",
            "cavis.video",
        ),
    ),
    ("scene", ("cavis.scene",)),
    ("automaton and metaball", ("cavis.automaton", "cavis.metaball")),
    ("run and render", ("cavis.run", "cavis.render")),
    ("analysis", ("cavis.analysis", "cavis._accessor_hook")),
    ("explore", ("cavis.explore",)),
    ("pipeline and distributed", ("cavis.pipeline", "cavis.distributed")),
    ("cli", ("cavis.cli", "cavis.bench", "cavis.__main__")),
)

#: imports ruled out within a layer: importer -> what it never imports
FORBIDDEN = {"cavis.render": ("cavis.run", "cavis.analysis", "cavis.explore")}

def _module_names(root):
    """Every module under ``root``, as dotted name -> (path, is a package)."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = [root.name, *path.relative_to(root).with_suffix("").parts]
        package = parts[-1] == "__init__"
        if package:
            parts.pop()
        modules[".".join(parts)] = (path, package)
    return modules


def import_graph(root):
    """The imports between the modules of the package at ``root``.

    Parameters
    ----------
    root : pathlib.Path
        The package's folder (its ``__init__.py`` inside).

    Returns
    -------
    dict
        importer -> {imported: line of the first such import}, over the
        package's own modules only, with each package's imports of its own
        submodules left out.
    """
    modules = _module_names(root)
    top = root.name

    def existing(name):
        while name not in modules:  # a name inside a module: the module
            name = name.rpartition(".")[0]
        return name

    graph = {name: {} for name in modules}
    for name, (path, package) in modules.items():
        here = name if package else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = here.split(".")
                    base = ".".join([*parts[: len(parts) - node.level + 1], *filter(None, [node.module])])
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for target in targets:
                if target != top and not target.startswith(top + "."):
                    continue
                target = existing(target)
                if target == name or (package and target.startswith(name + ".")):
                    continue
                graph[name].setdefault(target, node.lineno)
    return graph


def _layer(module):
    """The index in :data:`LAYERS` of ``module``'s layer, None if it has none."""
    best, found = -1, None
    for index, (_, entries) in enumerate(LAYERS):
        for entry in entries:
            below = entry != "cavis" and module.startswith(entry + ".")
            if (module == entry or below) and len(entry) > best:
                best, found = len(entry), index
    return found


def _within(module, entry):
    return module == entry or module.startswith(entry + ".")


def _rule_broken(importer, imported):
    """Why the import breaks a layer rule, or None."""
    low, high = _layer(importer), _layer(imported)
    if high > low:
        return f"up from {LAYERS[low][0]!r} to {LAYERS[high][0]!r}"
    for entry, never in FORBIDDEN.items():
        if _within(importer, entry) and any(_within(imported, n) for n in never):
            return f"{entry} never imports {', '.join(never)}"
    return None


def _components(graph):
    """The strongly connected components of ``graph`` with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in graph[node]:
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(component)

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _shortest_cycle(graph, start, within):
    """The shortest chain ``start -> ... -> start`` through the modules ``within``."""
    previous = {start: None}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for succ in sorted(graph[node]):
            if succ == start:
                chain = [node]
                while previous[chain[-1]] is not None:
                    chain.append(previous[chain[-1]])
                return [*reversed(chain), start]
            if succ in within and succ not in previous:
                previous[succ] = node
                queue.append(succ)
    raise AssertionError(f"{start} is in no cycle")


def cycles(graph):
    """One shortest cycle, as a chain of modules, per strongly connected component of ``graph``."""
    return [_shortest_cycle(graph, min(c), c) for c in _components(graph)]


@pytest.fixture(scope="module")
def graph():
    return import_graph(ROOT)


def test_walk_sees_in_function_relative_and_submodule_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import a\nfrom .sub import c\n")
    (pkg / "a.py").write_text("def f():\n    from .sub import b\n    import pkg.sub.c as c\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from .. import a, thing\nimport os\n")
    (pkg / "sub" / "c.py").write_text("from pkg.sub.b import name\n")
    assert {m: set(ts) for m, ts in import_graph(pkg).items()} == {
        "pkg": set(),  # its own submodules: fine
        "pkg.a": {"pkg.sub.b", "pkg.sub.c"},
        "pkg.sub": set(),
        "pkg.sub.b": {"pkg.a", "pkg"},
        "pkg.sub.c": {"pkg.sub.b"},
    }
    assert cycles(import_graph(pkg)) == [["pkg.a", "pkg.sub.b", "pkg.a"]]


def test_every_module_has_a_layer_and_every_layer_entry_a_module(graph):
    assert [m for m in sorted(graph) if _layer(m) is None] == []
    assert [e for _, entries in LAYERS for e in entries if e not in graph] == []


def test_no_cycle(graph):
    found = cycles(graph)
    assert found == [], "import cycles:\n" + "\n".join(" -> ".join(chain) for chain in found)


def test_imports_point_down(graph):
    broken = [
        f"{importer} -> {imported} (line {line}): {why}"
        for importer, targets in sorted(graph.items())
        for imported, line in sorted(targets.items())
        if (why := _rule_broken(importer, imported))
    ]
    assert broken == [], "imports against the layers:\n" + "\n".join(broken)
