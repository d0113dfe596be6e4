"""Bad input files and bad scene values, run as a user would: one line, exit code 2.

Each case writes one bad input into a fresh folder, runs a ``cavis`` verb on
it in a subprocess (``python -m cavis``) and checks that the verb exits with
code 2 after printing exactly one line, ``cavis: error: ...`` naming the
problem (and the file, where a file is at fault), with no traceback, no hang
and no output file or folder left behind.

The damaged files start from a valid state, series and run file written by
``cavis simulate`` (80 x 80 x 10, three states).
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from cavis.scene import default_scene, scene_to_toml

#: seconds a refusal may take at most (a hang ends the case)
TIMEOUT = 60


def _cavis(*argv):
    """Run ``python -m cavis ARGV``; return the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "cavis", *map(str, argv)],
                          capture_output=True, text=True, timeout=TIMEOUT)


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """Paths of a valid state, series and run file, written by ``cavis simulate``."""
    folder = tmp_path_factory.mktemp("good")
    for out in ("state.npz", "run.nc"):
        proc = _cavis("simulate", "--steps", 2, "--save-every", 1, "--out", folder / out)
        assert proc.returncode == 0, proc.stderr
    (folder / "scene.toml").write_text(scene_to_toml(default_scene()))
    return {"state": folder / "state.npz", "series": folder / "state.series.npz", "run": folder / "run.nc",
            "scene": folder / "scene.toml"}


# --------------------------------------------------------------------------
# builders: each writes the bad input to ``path``
# --------------------------------------------------------------------------
def scene(text):
    """A scene file holding ``text``."""
    return lambda path, good: path.write_text(text)


def raw(data):
    """A file holding the bytes ``data``."""
    return lambda path, good: path.write_bytes(data)


def fifo(path, good):
    """A named pipe: reading it would wait forever for a writer."""
    os.mkfifo(path)


def huge_scene(path, good):
    """A 17 MiB scene (sparse: written in no time)."""
    with open(path, "wb") as fh:
        fh.truncate(17 * 2**20)


def truncated(which):
    """The good ``which`` file cut to 60 % of its length."""
    def build(path, good):
        data = good[which].read_bytes()
        path.write_bytes(data[: len(data) * 3 // 5])
    build.suffix = ".nc" if which == "run" else ".npz"
    return build


def damaged(which, member="hum.npy"):
    """The good ``which`` file with 8 bytes inverted in the middle of ``member``'s compressed data."""
    def build(path, good):
        data = bytearray(good[which].read_bytes())
        with zipfile.ZipFile(good[which]) as zf:
            info = zf.getinfo(member)
        name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26: info.header_offset + 30])
        middle = info.header_offset + 30 + name_len + extra_len + info.compress_size // 2
        data[middle: middle + 8] = bytes(b ^ 0xFF for b in data[middle: middle + 8])
        path.write_bytes(bytes(data))
    return build


def huge_header(path, good):
    """A state whose .npy headers declare (100000, 100000, 1000) booleans (9 TiB) and hold no data."""
    header = {"descr": "|b1", "fortran_order": False, "shape": (100000, 100000, 1000)}
    with zipfile.ZipFile(path, "w") as zf:
        for name in ("hum", "act", "cld", "ext"):
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array_header_1_0(fh, header)


def series(**change):
    """The good series with the arrays in ``change`` replaced."""
    def build(path, good):
        with np.load(good["series"]) as npz:
            arrays = {name: npz[name] for name in npz.files}
        arrays.update({k: v(arrays) if callable(v) else v for k, v in change.items()})
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return build


def good_state(path, good):
    """The good state itself: the work asked for is what is wrong."""
    path.write_bytes(good["state"].read_bytes())


def good_run(path, good):
    """The good run file itself: the work asked for is what is wrong."""
    path.write_bytes(good["run"].read_bytes())


good_run.suffix = ".nc"


def _empty(name):
    """The array ``name`` cut to no states."""
    return lambda arrays: arrays[name][:0]


# --------------------------------------------------------------------------
# the cases: builder, file name, command (BAD: the bad file, OUT: the output) and the line expected
# --------------------------------------------------------------------------
SIMULATE = ("simulate", "--scene", "BAD", "--steps", 3, "--out", "OUT.npz")
RENDER = ("render", "BAD", "--out", "OUT", "--frames", 2, "--renderer", "numpy", "--video", "none")
VIEW = ("view", "BAD", "--out", "OUT.png")
#: an .npz state or series is read by cavis convert alone (with the scene it was run with)
CONVERT = ("convert", "BAD", "--scene", "SCENE", "OUT.nc")
INIT = ("simulate", "--init", "BAD", "--steps", 1, "--out", "OUT.npz")

CASES = {
    # scene files
    "scene not UTF-8": (raw(b"[lattice]\nshape = [8, 8, 4]  # caf\xe9\n"), SIMULATE,
                        r"scene '.*bad\.toml' is not UTF-8 text"),
    "scene nested 5000 deep": (scene("x = " + "[" * 5000 + "]" * 5000 + "\n"), SIMULATE,
                               r"scene '.*bad\.toml' is nested too deeply"),
    "scene is a FIFO": (fifo, SIMULATE, r"cannot read scene '.*bad\.toml': not a regular file"),
    "scene of 17 MiB": (huge_scene, RENDER, r"scene '.*bad\.toml' is 17 MiB, larger than the 16 MiB"),
    # scene values
    "seed -1": (scene("[seeding]\nseed = -1\n"), SIMULATE, r"seeding\.seed: must be >= 0, got -1"),
    "sun below the horizon": (scene("[sun]\nelevation = -10.0\n"), RENDER,
                              r"sun\.elevation: must be in \[0, 90\] degrees, got -10\.0: a sun below the horizon"),
    "spacing 1e308": (scene("[lattice]\nspacing = 1e308\n"), RENDER, r"lattice\.spacing: must be in \(0, 1e\+06\]"),
    "warmup 1e9 steps": (scene("[animation]\nwarmup_steps = 1e9\n"), RENDER,
                         r"animation\.warmup_steps: must be in \[0, 10000000\], got 1000000000"),
    "1e9 steps per second": (scene("[animation]\nsteps_per_second = 1e9\n"), RENDER,
                             r"animation: needs 1\.5e\+10 automaton steps .* at most 10000000"),
    "duration 1e12 s": (scene("[animation]\nduration = 1e12\n"), RENDER,
                        r"animation: .* is 2\.4e\+13 frames, at most 1000000"),
    "metaball radius 1e6": (scene("[metaball]\nradius = 1e6\n"), RENDER,
                            r"metaball\.radius: must be <= 64 \* lattice\.spacing \(64\)"),
    "t_ext 100000": (scene("[lattice]\nt_ext = 100000\n"), SIMULATE, r"lattice\.t_ext: must be in \[0, 65535\]"),
    "image 100000 wide": (scene("[camera]\nwidth = 100000\n"), RENDER, r"camera\.width: must be <= 16384 pixels"),
    "sun view 20000 wide": (scene("[render]\nsun_resolution = 20000\n"), RENDER,
                            r"render\.sun_resolution: must be <= 16384 pixels"),
    "textures of 4.7 TiB": (scene("[render]\ntexture_size = 100000\nlevels = 32\n"), RENDER,
                            r"render\.texture_size: .* needs about 7\.15e\+03 GiB of memory"),
    "lattice of 1e13 cells": (scene("[lattice]\nshape = [100000, 100000, 1000]\n"), RENDER,
                              r"lattice\.shape: .* needs about .* GiB"),
    # state files
    "state truncated": (truncated("state"), CONVERT, r"'.*bad\.npz' is not a valid \.npz file"),
    "state CRC damaged": (damaged("state"), INIT, r"'.*bad\.npz' is not a valid \.npz file"),
    "state declares 9 TiB": (huge_header, CONVERT,
                             r"'.*bad\.npz': 'hum' declares shape \(100000, 100000, 1000\) .* holds"),
    "state is a FIFO": (fifo, INIT, r"cannot read '.*bad\.npz': not a regular file"),
    # series files
    "series truncated": (truncated("series"), CONVERT, r"'.*bad\.npz' is not a valid \.npz file"),
    "series CRC damaged": (damaged("series"), CONVERT, r"'.*bad\.npz' is not a valid \.npz file"),
    "series shape of 2": (series(shape=np.array([80, 80])), CONVERT,
                          r"series '.*bad\.npz': 'shape' must be 3 sizes \(nx, ny, nz\), got shape \(2,\)"),
    "series 2-D steps": (series(steps=lambda a: a["steps"].reshape(1, 3)), CONVERT,
                         r"series '.*bad\.npz': 'steps' must be 1-dimensional, got shape \(1, 3\)"),
    "series object format": (series(format=np.array("cavis-series-1", dtype=object)), CONVERT,
                             r"series '.*bad\.npz': 'format' must be the string 'cavis-series-1', got dtype object"),
    "series of no steps": (series(**{n: _empty(n) for n in ("steps", "hum", "act", "cld", "ext", "age")}),
                           CONVERT, r"series '.*bad\.npz' holds no states"),
    "series steps 0, 2, 1": (series(steps=np.array([0, 2, 1])), CONVERT,
                             r"series '.*bad\.npz': 'steps' must increase, got 1 after 2"),
    "series uint8 hum": (series(hum=lambda a: a["hum"].astype(np.uint8)), CONVERT,
                         r"series '.*bad\.npz': 'hum' must be packed uint64 bit-planes, got dtype uint8"),
    # run files, and views a run or series cannot show
    "run truncated": (truncated("run"), VIEW, r"run '.*bad\.nc' cannot be read as netCDF-4: "),
    "run step not saved": (good_run, ("view", "BAD", "--step", 5, "--out", "OUT.png"),
                           r"--step 5: that step was not saved \(saved: steps 0 to 2 every 1\)"),
    "series slice and iso": (good_run,
                             ("view", "BAD", "--series", "--slice", "z=1", "--iso", 0.3, "--out", "OUT.gif"),
                             r"--series shows one panel per step: .* not --slice z=1 and --iso 0\.3"),
    "series with --step": (good_run, ("view", "BAD", "--series", "--step", 1, "--out", "OUT.png"),
                           r"--step picks one step, --series shows them all"),
    "z slice exaggerated": (good_run, ("view", "BAD", "--slice", "z=1", "--exaggeration", 2, "--out", "OUT.png"),
                            r"--exaggeration 2 stretches z in side slices"),
    # work beyond the machine
    "1000 samples per cell": (good_run, ("view", "BAD", "--iso", 0.3, "--samples-per-cell", 1000, "--out", "OUT.png"),
                              r"samples_per_cell 1000: a density grid of 83001x83001x13001 points needs about .* GiB"),
    "1e11 simulate steps": (good_state, ("simulate", "--init", "BAD", "--steps", 10**11, "--out", "OUT.npz"),
                            r"--steps: must be in \[0, 10000000\]"),
    "1e8 stats steps": (good_state, ("stats", "--steps", 10**8, "--out", "OUT"), r"--steps: must be in \[0, 10000000\]"),
}


@pytest.mark.parametrize("name", CASES)
def test_bad_input_is_one_line(tmp_path, good, name):
    build, command, expected = CASES[name]
    bad = tmp_path / ("bad.toml" if command in (SIMULATE, RENDER) else f"bad{getattr(build, 'suffix', '.npz')}")
    build(bad, good)
    before = set(tmp_path.iterdir())
    argv = [bad if a == "BAD" else good["scene"] if a == "SCENE" else tmp_path / a if str(a).startswith("OUT") else a
            for a in command]
    proc = _cavis(*argv)
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("cavis: error: "), proc.stderr
    assert re.search(expected, lines[0]), lines[0]
    assert set(tmp_path.iterdir()) == before  # no output, no temporary
