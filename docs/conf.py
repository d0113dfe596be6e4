"""Sphinx configuration of the cavis documentation (``scripts/run docs`` builds it into ``docs/_build/html``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # _gallery, the gallery's hooks
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

import _intersphinx  # noqa: E402
import cavis  # noqa: E402

project = "cavis"
author = "the cavis developers"
release = version = cavis.__version__ if hasattr(cavis, "__version__") else "0.1.0"

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
myst_enable_extensions = ["dollarmath", "amsmath"]
#: anchors for headings down to ###, so pages can link to a section of another (method.md#the-automaton)
myst_heading_anchors = 3
exclude_patterns = ["_build", "benchmarks", "guide/_*.md", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip"]
autosummary_generate = True
#: the outside projects' inventories, written from _intersphinx.TARGETS: nothing is fetched at build time
intersphinx_mapping = _intersphinx.write(ROOT / "docs" / "_build" / "inventories")
intersphinx_timeout = 1
#: every cross-reference must resolve (scripts/run docs turns warnings into errors)
nitpicky = True
templates_path = ["_templates"]
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
# VTK base classes (CloudActor is a vtkActor) bring hundreds of methods with C++ docstrings
numpydoc_show_inherited_class_members = False
autodoc_inherit_docstrings = False

#: every example runs at build time, offscreen, and the pictures it writes go into its page (_gallery.py)
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r".*\.py",
    "image_scrapers": ("_gallery.scrape_written_images",),
    "reset_argv": "_gallery.example_argv",
    "download_all_examples": False,
    "remove_config_comments": True,
}

html_theme = "pydata_sphinx_theme"
html_title = "cavis"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}


def _skip_outside(app, what, name, obj, skip, options):
    """Skip the classes and functions a module imports from outside cavis (NumPy, SciPy, VTK).

    autodoc would skip them too, but only after formatting their signatures and
    docstrings, which warns on some compiled classes.
    """
    module = getattr(obj, "__module__", None) if callable(obj) else None
    if isinstance(module, str) and not (module == "cavis" or module.startswith("cavis.")):
        return True
    return None


def setup(app):
    """Write the scene, command-line and API references from the code before the sources are read."""
    import _api_reference
    import _cli_reference
    import _scene_reference

    app.connect("builder-inited", _scene_reference.write)
    app.connect("builder-inited", _cli_reference.write)
    app.connect("autodoc-skip-member", _skip_outside)
    app.connect("config-inited", _api_reference.write)  # pages: they must exist before Sphinx lists the sources
