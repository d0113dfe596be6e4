"""The API reference documents every public name once, and its outside links need no download."""

import importlib
import pkgutil
import re
import zlib
from pathlib import Path

import pytest
from docs_modules import docs_module

import cavis


@pytest.fixture(scope="module")
def api():
    return docs_module("_api_reference")


def test_every_package_with_public_names_has_a_page(api):
    packages = [m.name for m in pkgutil.walk_packages(cavis.__path__, "cavis.") if m.ispkg]
    with_all = [p for p in ["cavis", *packages] if hasattr(importlib.import_module(p), "__all__")]
    assert with_all, "no package declares __all__"
    assert set(with_all) <= set(api.MODULES)
    for module in api.MODULES:
        mod = importlib.import_module(module)
        assert mod.__all__, module
        for name in mod.__all__:
            assert hasattr(mod, name), f"{module}.__all__ names {name}, which it lacks"
    # every module is on a page: public or internals, never both
    internal = api.internal_modules()
    assert not set(internal) & set(api.MODULES)
    assert "cavis.render.camera" in internal and "cavis.__main__" not in internal


def test_each_object_has_one_home_that_exports_and_contains_it(api):
    home = api.homes()
    by_object = {}
    for (module, name), where in home.items():
        obj = getattr(importlib.import_module(module), name)
        assert name in importlib.import_module(where).__all__
        if api._kind(obj) != "data":
            by_object.setdefault(id(obj), set()).add(f"{where}.{name}")
    assert all(len(places) == 1 for places in by_object.values()), \
        [p for p in by_object.values() if len(p) > 1]
    # the most specific exporting module that contains the definition
    assert home["cavis", "CloudAutomaton"] == "cavis.automaton"
    assert home["cavis", "open_run"] == "cavis.run"
    assert home["cavis.render.vtk_billboard", "VTKBillboardRenderer"] == "cavis.render"
    assert home["cavis.render.vtk_billboard", "BillboardActor"] == "cavis.render.vtk_billboard"


def test_pages_list_own_names_in_the_autosummary_and_the_others_as_aliases(api):
    home = api.homes()
    for module in api.MODULES:
        text = api.page(module, "lead", home)
        summary = re.search(r"\.\. autosummary::\n   :toctree: generated\n\n((?:   \S+\n)+)", text)
        listed = summary[1].split() if summary else []
        aliases = re.findall(r"^\.\. py:\w+:: (\w+)", text, flags=re.M)
        names = importlib.import_module(module).__all__
        assert sorted(listed + aliases) == sorted(names), module
        for name in aliases:
            assert f"`{home[module, name]}.{name}`" in text
    text = api.page("cavis", "lead", home)
    assert ".. py:function:: open_run(path, *, chunks=None)" in text


def test_internal_pages_leave_out_what_a_public_page_documents(api):
    home = api.homes()
    text = api.internal_page("cavis.automaton.automaton", home)
    assert ".. automodule:: cavis.automaton.automaton" in text
    assert re.search(r":exclude-members: .*\bCloudAutomaton\b", text)
    assert "exclude-members" not in api.internal_page("cavis.render.camera", home)


def test_writing_keeps_unchanged_pages_and_removes_stale_ones(api, tmp_path):
    api._write_pages(tmp_path, {"a": "one\n", "b": "two\n"})
    (tmp_path / "gone.md").write_text("stale")
    before = (tmp_path / "a.md").stat().st_mtime_ns
    api._write_pages(tmp_path, {"a": "one\n", "b": "three\n"})
    assert (tmp_path / "a.md").stat().st_mtime_ns == before
    assert (tmp_path / "b.md").read_text() == "three\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.md", "b.md"]


def test_shipped_inventories_are_sphinx_inventories_of_the_listed_objects(tmp_path):
    links = docs_module("_intersphinx")
    mapping = links.write(tmp_path)
    assert set(mapping) == set(links.TARGETS)
    for project, (root, path) in mapping.items():
        assert root.startswith("https://") and root.endswith("/")
        data = Path(path).read_bytes()
        head = data.split(b"\n", 4)
        assert head[0] == b"# Sphinx inventory version 2"
        assert head[1] == f"# Project: {project}".encode()
        assert b"compressed using zlib" in head[3]
        rows = zlib.decompress(head[4]).decode().splitlines()
        objects = links.TARGETS[project][1]
        assert len(rows) == len(objects)
        for row in rows:
            # name domain:role priority uri dispname, as Sphinx's reader splits it
            name, role, priority, uri, shown = re.fullmatch(r"(.+?)\s+(\S+:\S+)\s+(-?\d+)\s+(\S+)\s+(.*)", row).groups()
            assert objects[name][0] == role and shown == "-"
            assert uri.startswith(objects[name][1])
    # a second write of the same inventories leaves the files alone
    before = Path(mapping["numpy"][1]).stat().st_mtime_ns
    links.write(tmp_path)
    assert Path(mapping["numpy"][1]).stat().st_mtime_ns == before
