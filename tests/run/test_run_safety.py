"""Run files that would make cavis read other files or hang, damaged chunks and metadata: one line, exit 2.

A run file is HDF5, and HDF5 can keep a variable's data in other files
(external storage, virtual datasets) or name objects of other files
(external links). Pointed at a FIFO, reading such a file blocks forever;
pointed at a readable file, cavis would read it. :func:`cavis.open_run`
refuses all of them, anywhere in the file, before any data is read: each
case here is tried with a FIFO as the target, under a timeout, so a hang
fails the test. A chunk HDF5 cannot read is bad input naming the variable
and the saved step; a plain HDF5 file and damaged metadata say one line and
nothing more.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from cavis.automaton import CloudAutomaton, save_series
from cavis.errors import CavisError
from cavis.gl import available_backends
from cavis.run import check_run, open_run, state_at, write_run
from cavis.scene import scene_to_toml

from faults import cavis, one_line, snapshot
from test_run_write import small_scene

#: seconds a refusal may take at most: a read of a FIFO would block past it
TIMEOUT = 60

needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    """A run of the small scene: steps 0, 3 and 6."""
    path = tmp_path_factory.mktemp("good") / "good.nc"
    write_run(path, CloudAutomaton(scene=small_scene()), 6, every=3)
    return path


# --------------------------------------------------------------------------
# builders: each changes a copy of the good run at ``path`` so that it names ``target``
# --------------------------------------------------------------------------
def external_storage(name):
    """Variable ``name`` (a coordinate too) replaced by one whose data lie in the file ``target``."""
    def build(f, target):
        data = f[name][()]
        del f[name]
        f.create_dataset(name, data=data, external=[(str(target), 0, data.nbytes)])
    build.kind = "keeps its data in the external file"
    return build


def virtual(name):
    """Variable ``name`` (``group/name`` too) replaced by a virtual dataset mapping ``target``'s data."""
    def build(f, target):
        shape, dtype = (f[name].shape, f[name].dtype) if name in f else ((4,), np.uint8)
        with h5py.File(target, "w") as source:
            source.create_dataset("data", shape=shape, dtype=dtype)
        layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
        layout[...] = h5py.VirtualSource(str(target), "data", shape=shape)
        if name in f:
            del f[name]
        f.create_virtual_dataset(name, layout)
    build.kind = "is a virtual dataset"
    return build


def external_link(name):
    """A link ``name`` (in a group of its own too) to the object ``/data`` of ``target``."""
    def build(f, target):
        with h5py.File(target, "w") as source:
            source.create_dataset("data", data=np.zeros(4, np.uint8))
        f[name] = h5py.ExternalLink(str(target), "/data")
    build.kind = "is an external link to"
    return build


def soft_link(name):
    """A soft link ``name`` to a path through an external link (``target`` is that link's file)."""
    def build(f, target):
        with h5py.File(target, "w") as source:
            source.create_dataset("data", data=np.zeros(4, np.uint8))
        f["hidden/outside"] = h5py.ExternalLink(str(target), "/")
        f[name] = h5py.SoftLink("/hidden/outside/data")
    build.kind = "is a soft link"
    return build


#: case -> (builder, whether the target is made a FIFO after the file is built)
OUTSIDE = {
    "external storage of cld, a FIFO": (external_storage("cld"), True),
    "external storage of the coordinate x, a file": (external_storage("x"), False),
    "virtual age, a FIFO": (virtual("age"), True),
    "virtual dataset in a group, a FIFO": (virtual("extra/more/v"), True),
    "external link, a FIFO": (external_link("elsewhere"), True),
    "external link in a group, a file": (external_link("extra/deep/link"), False),
    "soft link through an external link": (soft_link("alias"), True),
}


def outside_run(folder, good_run, case):
    """A copy of the good run changed by ``OUTSIDE[case]``; returns (path, target, what the message says)."""
    build, fifo = OUTSIDE[case]
    path, target = folder / "outside.nc", folder / "target.bin"
    shutil.copy(good_run, path)
    with h5py.File(path, "r+") as f:
        build(f, target)
    if fifo:
        target.unlink()
        os.mkfifo(target)
    return path, target, build.kind


def damage_chunk(good_run, path, name="cld", index=1):
    """A copy of the good run with the compressed bytes of variable ``name`` at saved step ``index`` inverted."""
    shutil.copy(good_run, path)
    with h5py.File(path, "r") as f:
        var = f[name]
        info = var.id.get_chunk_info_by_coord((index,) + (0,) * (var.ndim - 1))
    with open(path, "r+b") as fh:
        fh.seek(info.byte_offset + 2)  # past the zlib header: the stream itself is damaged
        data = fh.read(info.size - 2)
        fh.seek(info.byte_offset + 2)
        fh.write(bytes(b ^ 0xFF for b in data))
    return path


def in_child(code, timeout=TIMEOUT):
    """Run Python ``code`` in a subprocess (a hang ends it); returns the CompletedProcess."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout)


# --------------------------------------------------------------------------
# other files
# --------------------------------------------------------------------------
@pytest.mark.parametrize("case", OUTSIDE)
def test_open_run_refuses_a_file_that_names_other_files(tmp_path, good_run, case):
    path, target, kind = outside_run(tmp_path, good_run, case)
    child = in_child(f"""
        from cavis.errors import CavisError
        from cavis.run import open_run
        try:
            open_run({str(path)!r}).load()
        except CavisError as exc:
            print(exc)
        """)
    message = child.stdout.strip()
    assert child.returncode == 0 and not child.stderr, child.stderr
    assert message.startswith(f"run {str(path)!r}: ") and kind in message and "\n" not in message, message
    assert message.endswith("a run reads no other file"), message


@pytest.mark.parametrize("verb", ["stats", "view", "check"])
@pytest.mark.parametrize("case", ["external storage of cld, a FIFO", "virtual age, a FIFO",
                                  "external link in a group, a file"])
def test_every_verb_refuses_it_at_once(tmp_path, good_run, case, verb):
    if verb == "view" and not available_backends():
        pytest.skip("no OpenGL library")
    path, _, kind = outside_run(tmp_path, good_run, case)
    before = snapshot(tmp_path)
    args = {"stats": ["--out", tmp_path / "out"], "view": ["--out", tmp_path / "v.png"], "check": []}[verb]
    one_line(cavis(verb, path, *args, timeout=TIMEOUT), 2, str(path), kind)
    assert snapshot(tmp_path) == before


# --------------------------------------------------------------------------
# damaged chunks
# --------------------------------------------------------------------------
def test_a_damaged_chunk_names_the_variable_and_the_step(tmp_path, good_run):
    path = damage_chunk(good_run, tmp_path / "damaged.nc")
    want = rf"^run '{path}': variable 'cld' at step 3 cannot be read, the file is damaged \(.+\)$"
    with open_run(path) as ds:
        assert state_at(ds, 0)["cld"].shape == (24, 20, 6)  # the other steps read
        with pytest.raises(CavisError, match=want):
            state_at(ds, 3)
    with pytest.raises(CavisError, match=want):
        check_run(path)
    with open_run(path, chunks={"step": 1}) as ds:  # dask reads it the same way
        from cavis.run import read_variable

        with pytest.raises(CavisError, match=want):
            read_variable(ds, "cld")


@pytest.mark.parametrize("verb", ["stats", "view", "check", "explore"])
def test_every_verb_says_which_chunk_is_damaged(tmp_path, good_run, verb):
    if verb in ("view", "explore") and not available_backends():
        pytest.skip("no OpenGL library")
    path = damage_chunk(good_run, tmp_path / "damaged.nc")
    before = snapshot(tmp_path)
    args = {"stats": ["--out", tmp_path / "out"], "view": ["--step", 3, "--out", tmp_path / "v.png"],
            "check": [], "explore": ["--port", 0]}[verb]
    one_line(cavis(verb, path, *args, timeout=TIMEOUT), 2, str(path), "variable 'cld' at step 3", "damaged")
    assert snapshot(tmp_path) == before


# --------------------------------------------------------------------------
# plain HDF5, damaged metadata
# --------------------------------------------------------------------------
def test_a_plain_hdf5_file_is_one_line_without_warnings(tmp_path):
    path = tmp_path / "plain.h5"
    with h5py.File(path, "w") as f:
        f["a"] = np.zeros((3, 4))  # no dimension names: xarray's phony_dims would warn
    one_line(cavis("stats", path, "--out", tmp_path / "out", timeout=TIMEOUT), 2, "is not a cavis run")
    assert not (tmp_path / "out").exists()


def _garbage_scene(good_run, path):
    shutil.copy(good_run, path)
    with h5py.File(path, "r+") as f:
        f.attrs["scene"] = "\x7f garbage = [[["


def _overwritten_metadata(good_run, path):
    data = bytearray(good_run.read_bytes())
    with h5py.File(good_run, "r") as f:
        where = f["x"].id.get_offset() - 400  # the object headers before the coordinate's data
    data[where:where + 16] = b"\xa5" * 16
    path.write_bytes(bytes(data))


def _truncated(good_run, path):
    data = good_run.read_bytes()
    path.write_bytes(data[: len(data) * 3 // 5])


@pytest.mark.parametrize("damage", [_garbage_scene, _overwritten_metadata, _truncated])
def test_damaged_metadata_is_one_line_and_no_more(tmp_path, good_run, damage):
    path = tmp_path / "damaged.nc"
    damage(good_run, path)
    before = snapshot(tmp_path)
    for verb, args in (("stats", ["--out", tmp_path / "out"]), ("check", [])):
        run = cavis(verb, path, *args, timeout=TIMEOUT)
        one_line(run, 2, str(path))
        assert "Exception ignored" not in run.stderr
    assert snapshot(tmp_path) == before


# --------------------------------------------------------------------------
# cavis check: values out of range
# --------------------------------------------------------------------------
@pytest.mark.parametrize("name, value, why", [("hum", 7, "a flag is 0 or 1"), ("ext", 2, "a flag is 0 or 1"),
                                              ("age", None, "lattice.t_ext is")])
def test_check_finds_a_value_out_of_range_and_names_its_cell(tmp_path, good_run, name, value, why):
    path = tmp_path / "bad.nc"
    shutil.copy(good_run, path)
    assert "OK" in one_line_ok(cavis("check", path, timeout=TIMEOUT))  # the copy is whole before the change
    t_ext = small_scene().lattice.t_ext
    value = t_ext + 1 if value is None else value
    with h5py.File(path, "r+") as f:
        assert f[name].shape == (3, 6, 20, 24)  # (step, z, y, x)
        f[name][2, 4, 3, 5] = value  # step 6, cell x 5, y 3, z 4
    before = snapshot(tmp_path)
    one_line(cavis("check", path, timeout=TIMEOUT), 2, f"variable {name!r} at step 6 holds {value}",
             "(x, y, z) = (5, 3, 4)", why)
    assert snapshot(tmp_path) == before


def one_line_ok(run):
    """The run exited 0 and printed one line on stdout and nothing on stderr; returns the line."""
    assert run.returncode == 0 and run.stderr == "", run.stderr
    lines = run.stdout.strip().splitlines()
    assert len(lines) == 1, run.stdout
    return lines[0]


@pytest.mark.parametrize("verb", ["stats", "check", "view", "explore"])
def test_an_npz_is_refused_by_every_reader_with_how_to_convert_it(tmp_path, states_at, verb):
    scene = small_scene()
    states = states_at(scene, [0, 3])
    save_series(tmp_path / "s.npz", [0, 3], [states[0], states[3]])
    before = snapshot(tmp_path)
    args = {"stats": ["--out", tmp_path / "out"], "check": [], "view": ["--out", tmp_path / "v.png"],
            "explore": ["--port", 0]}[verb]
    line = one_line(cavis(verb, tmp_path / "s.npz", *args, timeout=TIMEOUT), 2, f"'{tmp_path / 's.npz'}'",
                    "stores no scene", "cavis convert OLD.npz --scene SCENE.toml RUN.nc")
    assert "scene=" not in line
    assert snapshot(tmp_path) == before
