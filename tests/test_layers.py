"""cavis's own imports point down a house of layers and make no cycle (issue 29).

The import graph is read from the source, not from ``sys.modules``: an AST
walk over every module under ``cavis/`` takes each ``import`` and ``from ...
import`` statement, at module level and inside functions alike, resolves
relative imports, and resolves ``from pkg import name`` to the submodule
``pkg.name`` where there is one. A package's ``__init__`` importing its own
submodules is fine (that is how a package offers its names); a submodule
importing its parent package is an import of the parent's ``__init__``.

An import of cavis's own modules inside a function stays there only for a
reason, written as a comment on the import's line (:data:`REASON`).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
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

#: the comment an import of cavis's own modules inside a function carries, saying why it is not at
#: the top of its module: ``optional:`` it needs an optional extra (trame, dask, mitsuba, pyarrow,
#: selenium); ``pyvista/VTK:`` it imports VTK (OpenGL classes that fail to load without a GL
#: library, or pyvista where the module imports it only when drawing); ``light:`` it would make a
#: module that must import fast (``import cavis``, ``cavis --help``, xarray's import) import more;
#: ``cycle:`` the cycle that moving code cannot break, named
REASON = re.compile(r"#.*\b(optional|pyvista/VTK|VTK|OpenGL|light|cycle):\s*\S")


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


def in_function_imports(root):
    """The imports of the package's own modules inside a function, at any depth.

    Parameters
    ----------
    root : pathlib.Path
        The package's folder.

    Returns
    -------
    list of (str, pathlib.Path, int, list of str)
        (importing module, its file, the statement's first line, the
        statement's lines), in the order of the files and their lines.
    """
    top = root.name
    found = []
    for name, (path, package) in _module_names(root).items():
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()

        def own(node):
            if isinstance(node, ast.ImportFrom):
                return node.level > 0 or (node.module or "") == top or (node.module or "").startswith(top + ".")
            if isinstance(node, ast.Import):
                return any(a.name == top or a.name.startswith(top + ".") for a in node.names)
            return False

        def visit(node, in_function):
            for child in ast.iter_child_nodes(node):
                if in_function and own(child):
                    found.append((name, path, child.lineno, lines[child.lineno - 1 : child.end_lineno]))
                visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)))

        visit(ast.parse(text, str(path)), False)
    return found


def _part(module):
    """The top-level module or subpackage ``module`` belongs to (``cavis.render._vtk.clouds`` -> ``cavis.render``)."""
    return ".".join(module.split(".")[:2])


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


def test_in_function_imports_are_found_at_any_depth(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import a\n\ndef f():\n    import os\n    from .sub import b  # light: x\n")
    (pkg / "a.py").write_text(
        "import pkg.sub\n"
        "class C:\n"
        "    from . import sub\n"  # a class body: not a function
        "    def m(self):\n"
        "        def inner():\n"
        "            import pkg.sub.b as b\n"
        "        from pkg import (\n"
        "            a,\n"
        "        )  # cycle: pkg.a -> pkg\n"
    )
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("async def g():\n    from .. import a\n")
    found = [(m, line, "\n".join(text)) for m, _, line, text in in_function_imports(pkg)]
    assert found == [
        ("pkg", 5, "    from .sub import b  # light: x"),
        ("pkg.a", 6, "            import pkg.sub.b as b"),
        ("pkg.a", 7, "        from pkg import (\n            a,\n        )  # cycle: pkg.a -> pkg"),
        ("pkg.sub.b", 2, "    from .. import a"),
    ]
    assert [bool(REASON.search(text)) for *_, text in found] == [True, False, True, False]


def _parts():
    return sorted({_part(m) for m in _module_names(ROOT)})


@pytest.mark.parametrize("part", _parts())
def test_in_function_imports_say_why(part):
    unexplained = [
        f"{path.relative_to(ROOT.parent)}:{line}: {text[0].strip()}"
        for module, path, line, text in in_function_imports(ROOT)
        if _part(module) == part and not REASON.search("\n".join(text))
    ]
    assert unexplained == [], (
        "imports of cavis inside a function with no reason on the line (hoist them, or say why, see REASON):\n"
        + "\n".join(unexplained)
    )


#: what the starts that ``light:`` keeps light never import: the heavy dependencies and the optional extras
HEAVY = ("xarray", "pandas", "pyvista", "vtk", "vtkmodules", "matplotlib", "trame", "dask", "mitsuba", "pyarrow",
         "selenium")

_HELP = """
import contextlib, io, runpy, sys
sys.argv = ["cavis", "--help"]
with contextlib.redirect_stdout(io.StringIO()):
    try:
        runpy.run_module("cavis", run_name="__main__")
    except SystemExit:
        pass
"""


@pytest.mark.parametrize("start", ["import cavis", _HELP], ids=["import cavis", "cavis --help"])
def test_the_light_starts_import_nothing_heavy(start):
    code = f"{start}\nimport sys\nprint(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
