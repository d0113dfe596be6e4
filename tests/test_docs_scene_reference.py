"""The documentation's table of scene keys names every key loading accepts, each with its meaning."""

import dataclasses
import re

from docs_modules import docs_module


def test_every_scene_key_is_in_the_reference_with_a_default_and_a_meaning():
    from cavis import scene

    text = docs_module("_scene_reference").markdown()
    tables = {f.name: f.type if isinstance(f.type, type) else getattr(scene, f.type)
              for f in dataclasses.fields(scene.Scene)}
    tables["seeding.control"] = scene.Keyframe
    sections = {part.split("`", 2)[1]: part for part in text.split("### ")[1:]}
    for table, cls in tables.items():
        heading = f"[{table}]" if table != "seeding.control" else "[[seeding.control]] and [[seeding.control.keyframes]]"
        assert heading in sections, table
        for f in dataclasses.fields(cls):
            row = re.search(rf"^\| `{f.name}` \| ([^|]+) \| (.+?) \| (.+) \|$", sections[heading], flags=re.M)
            assert row, f"{table}.{f.name} is missing"
            assert row[1].strip() and row[3].strip(), f"{table}.{f.name} has no type or meaning"
    # a key the dataclasses do not have is refused by loading, and absent here
    assert "`no_such_key`" not in text
