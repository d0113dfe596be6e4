"""The gallery's hooks for sphinx-gallery: each example writes its pictures into its own folder, shown as it goes.

The examples write PNG and GIF files (they never open a window), so
instead of matplotlib's or PyVista's scrapers the gallery gives each
example an output folder (its ``argv[1]``, :func:`example_argv`) and, after
each ``# %%`` block, shows the pictures the block wrote there
(:func:`scrape_written_images`). Animation frames (``frames/`` folders)
are left out; their GIF or contact sheet is shown.

sphinx-gallery takes both by name (``"_gallery.example_argv"``), so the
configuration stays picklable.
"""

from __future__ import annotations

import shutil
from pathlib import Path

#: where the examples write, below the build folder (not a source folder: Sphinx would read it)
OUT = Path(__file__).resolve().parent / "_build" / "gallery-out"
#: the pictures shown
SUFFIXES = (".png", ".gif")
#: folders whose pictures are not shown (an animation's frames)
SKIPPED = ("frames",)

_seen = {}


def _out_dir(src_file):
    return OUT / Path(src_file).stem


def example_argv(gallery_conf, script_vars):
    """The example's command line: its own, emptied output folder."""
    out = _out_dir(script_vars["src_file"])
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    _seen[str(out)] = set()
    return [str(out)]


def _written(out):
    return sorted(p for p in out.rglob("*") if p.suffix.lower() in SUFFIXES
                  and not set(p.relative_to(out).parts[:-1]) & set(SKIPPED))


def scrape_written_images(block, block_vars, gallery_conf):
    """reST showing the pictures the block just wrote into the example's folder (new or rewritten)."""
    from sphinx_gallery.scrapers import figure_rst

    out = _out_dir(block_vars["src_file"])
    seen = _seen.setdefault(str(out), set())
    new = []
    for path in _written(out) if out.is_dir() else ():
        key = (str(path), path.stat().st_mtime_ns)
        if key not in seen:
            seen.add(key)
            new.append(path)
    shown = []
    for path, target in zip(new, block_vars["image_path_iterator"]):
        target = Path(target).with_suffix(path.suffix.lower())
        shutil.copyfile(path, target)
        shown.append(target)
    return figure_rst(shown, gallery_conf["src_dir"]) if shown else ""
