"""``cavis bench``: every bad option value is one line and exit code 2, before any work or output (issue 31).

Each case runs the CLI in a subprocess, in an empty folder as its working
folder and with ``TMPDIR`` an empty folder of its own, so that anything a
benchmark would create (its output folder, a cache, a temporary folder)
shows up in their snapshots. A rejection prints nothing on stdout (not even
the machine's description) and takes about an interpreter's start-up: a case
that runs into the timeout is doing work before it checks its options.
"""

from __future__ import annotations

import os

import pytest
from faults import cavis, one_line, snapshot

from cavis.limits import MAX_SEED, MAX_SPP, MAX_STEPS

#: what a case puts in the working folder first: a regular file, or (None) a folder
FILE, FOLDER = b"not a folder\n", None
#: seconds a rejection may take: start-up on a loaded machine, far from any benchmark's work
TIMEOUT = 60

#: (arguments after ``cavis bench``, words the error line must contain, working folder's contents)
CASES = [
    # ca
    (["ca", "--repeats", "-1"], ["--repeats", ">= 1", "-1"], {}),
    (["ca", "--repeats", "0"], ["--repeats", ">= 1"], {}),
    (["ca", "--repeats", "100000000"], ["--repeats", "<="], {}),
    (["ca", "--repeats", "many"], ["--repeats", "integer", "'many'"], {}),
    (["ca", "--sizes", "0x0x0"], ["--sizes", "'0x0x0'"], {}),
    (["ca", "--sizes", "100000x100000x1000"], ["--sizes", "100000x100000x1000", "memory"], {}),
    (["ca", "--sizes", "80x80"], ["--sizes", "three sizes"], {}),
    (["ca", "--sizes", "80x80x10,axbxc"], ["--sizes", "NXxNYxNZ"], {}),
    # metaball
    (["metaball", "--seed", "-1"], ["--seed", "-1"], {}),
    (["metaball", "--seed", str(MAX_SEED + 1)], ["--seed"], {}),
    (["metaball", "--repeat", "0"], ["--repeat", ">= 1"], {}),
    (["metaball", "--radii", "3", "0"], ["--radii", "> 0"], {}),
    (["metaball", "--radii", "nan"], ["--radii", "nan"], {}),
    (["metaball", "--radii", "1000"], ["--radii", "1000"], {}),
    # frame
    (["frame", "--frames", "0"], ["--frames", ">= 1"], {}),
    (["frame", "--frames", "1e3"], ["--frames", "integer"], {}),
    (["frame", "--animation", "-1"], ["--animation", ">= 0"], {}),
    (["frame", "--animation", "360"], ["--animation", "<= 359", "the scene's frames"], {}),
    # render: its folder, the files it writes there, its numbers
    (["render", "--out", "FILE"], ["--out", "'FILE'", "not a folder"], {"FILE": FILE}),
    (["render", "--out", "FILE/report"], ["--out", "FILE"], {"FILE": FILE}),
    (["render", "--out", "DIR"], ["--out file", "report.md", "folder"], {"DIR": FOLDER, "DIR/report.md": FOLDER}),
    (["render", "--out", "DIR", "--scenes", "paper", "--no-scaling"], ["--out file", "images_paper.png"],
     {"DIR": FOLDER, "DIR/images_paper.png": FOLDER}),
    (["render", "--out", "DIR", "--scenes", "--sweeps", "kappa"], ["--out file", "sweep_kappa.png"],
     {"DIR": FOLDER, "DIR/sweep_kappa.png": FOLDER}),
    (["render", "--out", "DIR"], ["--out cache", "not a folder"], {"DIR": FOLDER, "DIR/cache": FILE}),
    (["render", "--out", "NEW", "--frames", "0"], ["--frames", ">= 1"], {}),
    (["render", "--out", "DIR", "--frames", "-5"], ["--frames", ">= 1"], {"DIR": FOLDER}),
    (["render", "--out", "NEW", "--reference-spp", "0"], ["--reference-spp", ">= 1"], {}),
    (["render", "--out", "NEW", "--reference-spp", str(MAX_SPP + 1)], ["--reference-spp", f"<= {MAX_SPP}"], {}),
    # sun-resolution
    (["sun-resolution", "--cache", "FILE"], ["--cache", "'FILE'", "not a folder"], {"FILE": FILE}),
    (["sun-resolution", "--cache", "FILE/cache"], ["--cache", "FILE"], {"FILE": FILE}),
    (["sun-resolution", "--frames", "0"], ["--frames", ">= 1"], {}),
    (["sun-resolution", "paper", "no-such-scene"], ["SCENE", "'no-such-scene'", "known"], {}),
    # scale
    (["scale", "--workers", "0"], ["--workers", ">= 1"], {}),
    (["scale", "--workers", "1", "100000"], ["--workers", "per CPU core"], {}),
    (["scale", "--frames", "0"], ["--frames", ">= 1"], {}),
    (["scale", "--frames", "100000"], ["--frames", "the scene's frames"], {}),
    (["scale", "--scheduler", "localhost"], ["--scheduler", "'localhost'"], {}),
    (["scale", "--scene", "missing.toml"], ["missing.toml"], {}),
    # stats
    (["stats", "--repeats", "2"], ["--repeats", ">= 3"], {}),
    (["stats", "--warmup", "-1"], ["--warmup", ">= 0"], {}),
    (["stats", "--warmup", str(MAX_STEPS + 1)], ["--warmup", f"<= {MAX_STEPS}"], {}),
    # fill
    (["fill", "--repeats", "0"], ["--repeats", ">= 1"], {}),
]


def _make(folder, contents):
    """Create ``contents`` (relative path -> bytes of a file, or None for a folder) under ``folder``."""
    for name, data in contents.items():
        path = folder / name
        if data is None:
            path.mkdir(parents=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


@pytest.mark.parametrize(("args", "words", "contents"), CASES,
                         ids=[" ".join(args) + (f" [{', '.join(c)}]" if c else "") for args, _, c in CASES])
def test_a_bad_bench_option_is_one_line_before_any_work(args, words, contents, tmp_path):
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    _make(work, contents)
    before = snapshot(work)
    run = cavis("bench", *args, timeout=TIMEOUT, cwd=work, env=dict(os.environ, TMPDIR=str(temp)))
    one_line(run, 2, *words)
    assert run.stdout == ""
    assert snapshot(work) == before
    assert snapshot(temp) == {}


def test_every_bench_is_covered():
    from cavis.cli.bench import BENCHMARKS

    assert {args[0] for args, _, _ in CASES} == set(BENCHMARKS)
