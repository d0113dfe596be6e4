"""The reference of every scene table and key, written from the scene's own dataclasses at build time.

:mod:`cavis.scene` defines each table as a dataclass: its fields are the
keys loading accepts (an unknown key is refused), the paper's scene
(:func:`cavis.scene.default_scene`, from which a scene file starts) the values
a scene without the key gets (a control point's keys, which the paper's points
do not share: the dataclass's defaults), and the dataclass's numpydoc
``Attributes`` their meanings. This module turns those three into one Markdown table per
TOML table, so the documentation cannot drift from what loading validates.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

#: the page part written at build time (included by guide/scenes.md; ignored by git)
OUT = Path(__file__).resolve().parent / "guide" / "_scene_keys.md"


def _toml(value):
    if value is None:
        return "(none)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _meanings(cls):
    """Field name -> one-line meaning, from the class's numpydoc ``Attributes``."""
    from numpydoc.docscrape import ClassDoc

    out = {}
    for entry in ClassDoc(cls, config={"show_class_members": False})["Attributes"]:
        text = " ".join(" ".join(entry.desc).split())
        text = re.sub(r":(\w+):`", r"{\1}`", text)  # reST roles as MyST roles
        for name in entry.name.split(","):
            out[name.strip()] = (entry.type, text.replace("|", "\\|"))
    return out


def _default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return None if dataclasses.is_dataclass(value) else value
    return None


def _table(cls, heading, paper=None):
    """The rows of one table; ``paper``: the paper scene's table, whose values a file without the key gets."""
    meanings = _meanings(cls)
    first = (cls.__doc__ or "").strip().splitlines()[0]
    rows = [f"### `{heading}`", "", first, "", "| key | type | default | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        kind, text = meanings.get(f.name, ("", ""))
        default = _default(f) if paper is None else getattr(paper, f.name)
        if f.name == "control":
            shown = f"the paper's {len(default)} points, see below" if default else "see below"
        else:
            shown = f"`{_toml(default)}`"
        rows.append(f"| `{f.name}` | {kind} | {shown} | {text} |")
    return rows + [""]


def markdown():
    """The reference as Markdown: every table of :class:`cavis.scene.Scene`, then the control points."""
    from cavis import scene

    paper = scene.default_scene()
    lines = []
    for f in dataclasses.fields(scene.Scene):
        lines += _table(f.type if isinstance(f.type, type) else getattr(scene, f.type), f"[{f.name}]",
                        getattr(paper, f.name))
    lines += _table(scene.Keyframe, "[[seeding.control]] and [[seeding.control.keyframes]]")
    return "\n".join(lines) + "\n"


def write(app=None):
    """Write :data:`OUT` (a ``builder-inited`` hook), unchanged if it already says the same."""
    text = markdown()
    if not OUT.exists() or OUT.read_text() != text:
        OUT.write_text(text)
