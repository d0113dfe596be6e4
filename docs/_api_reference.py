"""The API reference, written from the modules' own ``__all__`` at build time.

Each public module's ``__all__`` is the one list of its public names.
This module writes one page per module in :data:`MODULES` (its docstring,
then an autosummary of its names), so the reference cannot miss a name
nor list one that is gone.

A name that several modules export (``cavis.CloudAutomaton`` is
``cavis.automaton.CloudAutomaton``) is documented once, at its home: the
most specific listed module that exports it and contains its definition.
The other modules' pages list it as an alias pointing there, so a
reference to either spelling resolves and no object is described twice.

Every other module gets an internals page (its docstring and members, less
the names documented at a public home), for the next person to change the
code and for the docstrings' references to the modules behind the API.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

#: the public modules, each with the line its page opens with
MODULES = {
    "cavis": "The names most scripts need, importable from the package itself.",
    "cavis.scene": "Scenes: the tables of a scene file, loading, validation and writing.",
    "cavis.automaton": "The cellular automaton on bit-planes, and its states as files.",
    "cavis.metaball": "Metaballs: the continuous density, its integrals and the billboard texture.",
    "cavis.render": "The renderers, and the clouds as a prop of a PyVista scene.",
    "cavis.render.vtk_billboard": "The paper's renderer as a VTK actor: the sun pass and the eye pass on the GPU.",
    "cavis.render.vtk_march": "The light-volume ray marcher as a VTK actor.",
    "cavis.render.lightvolume": "The light volume: the sun's light on a grid, for thick clouds.",
    "cavis.render.image": "Linear radiance to sRGB bytes and PNG files.",
    "cavis.run": "Runs: the automaton's steps in one self-describing netCDF file.",
    "cavis.pipeline": "Animations: the frames of a scene rendered, resumed and encoded.",
    "cavis.distributed": "Animations rendered on a Dask cluster.",
    "cavis.analysis": "Analysis: PyVista views, statistics, tables and plots of runs.",
    "cavis.explore.session": "The interactive explorer's views, drawn offscreen.",
    "cavis.explore.app": "The interactive explorer as a trame web application.",
    "cavis.errors": "The exceptions that reach users as one-line messages.",
}

#: the pages written at build time (ignored by git): public modules, and the internals behind them
OUT = Path(__file__).resolve().parent / "api" / "modules"
INTERNALS = Path(__file__).resolve().parent / "api" / "internals"


def internal_modules(package="cavis"):
    """Every module of ``package`` that is not in :data:`MODULES` (nor ``__main__``), sorted."""
    root = importlib.import_module(package)
    names = [m.name for m in pkgutil.walk_packages(root.__path__, package + ".")]
    return sorted(n for n in names if n not in MODULES and not n.endswith(".__main__"))


#: the cross-reference role of each kind of object
_ROLES = {"class": "class", "function": "func", "data": "data"}


def _signature(obj):
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return "(...)"


def _kind(obj):
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "data"


def homes(modules=MODULES):
    """Map ``(module, name)`` to the module whose page documents that object.

    Parameters
    ----------
    modules : iterable of str
        Module names, each with an ``__all__``.

    Returns
    -------
    dict
        ``(module, name) -> home module``, for every name of every module.
    """
    exports = {m: importlib.import_module(m).__all__ for m in modules}
    out = {}
    for module, names in exports.items():
        for name in names:
            obj = getattr(importlib.import_module(module), name)
            sharing = [m for m, n in exports.items()
                       if name in n and getattr(importlib.import_module(m), name) is obj]
            defined = getattr(obj, "__module__", None) if _kind(obj) != "data" else None
            containing = [m for m in sharing if defined and (defined == m or defined.startswith(m + "."))]
            out[module, name] = max(containing, key=len) if containing else sharing[0]
    return out


def page(module, lead, home):
    """The Markdown page of one module (``home`` as :func:`homes` returns it)."""
    mod = importlib.import_module(module)
    own = [n for n in mod.__all__ if home[module, n] == module]
    aliases = [n for n in mod.__all__ if home[module, n] != module]
    lines = [f"# `{module}`", "", lead, "", "```{eval-rst}", f".. automodule:: {module}", "   :no-members:", "",
             f".. currentmodule:: {module}", ""]
    if own:
        lines += [".. autosummary::", "   :toctree: generated", ""] + [f"   {n}" for n in own] + [""]
    lines += ["```", ""]
    if aliases:
        lines += ["## Names documented elsewhere", "", "```{eval-rst}"]
        for name in aliases:
            obj = getattr(mod, name)
            kind = _kind(obj)
            signature = _signature(obj) if kind == "function" else ""
            lines += [f".. py:{kind}:: {name}{signature}", f"   :module: {module}", "",
                      f"   The same object as :{_ROLES[kind]}:`{home[module, name]}.{name}`.", ""]
        lines += ["```", ""]
    return "\n".join(lines)


def internal_page(module, home):
    """The Markdown page of a module behind the API: its members less those with a public home."""
    mod = importlib.import_module(module)
    public = {id(getattr(importlib.import_module(m), n)) for (m, n) in home}
    documented_elsewhere = sorted(n for n, obj in vars(mod).items()
                                  if not n.startswith("_") and id(obj) in public and _kind(obj) != "data")
    lines = [f"# `{module}`", "", "```{eval-rst}", f".. automodule:: {module}", "   :members:", "   :undoc-members:"]
    if documented_elsewhere:
        lines.append("   :exclude-members: " + ", ".join(documented_elsewhere))
    return "\n".join(lines + ["```", ""])


def _write_pages(folder, pages):
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in pages.items():
        path = folder / f"{name}.md"
        if not path.exists() or path.read_text() != text:  # untouched pages keep Sphinx's cache valid
            path.write_text(text)
    for stale in folder.glob("*.md"):
        if stale.stem not in pages:
            stale.unlink()


def write(app=None, config=None):
    """Write every module's page into :data:`OUT` and :data:`INTERNALS`.

    The ``config-inited`` hook of ``conf.py``: the pages are sources, so they
    must exist before Sphinx lists the documents to read.
    """
    home = homes()
    _write_pages(OUT, {m: page(m, lead, home) for m, lead in MODULES.items()})
    _write_pages(INTERNALS, {m: internal_page(m, home) for m in internal_modules()})
