"""``benchmarks/explore.py``: every bad option is one line and exit 2 before any work or output; its scene.

As ``cavis bench``'s options (tests/test_bench_bad_input.py): the script runs
in a subprocess, in an empty working folder and with ``TMPDIR`` an empty
folder of its own, so anything it would create shows up in their snapshots.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from faults import snapshot

from cavis.limits import MAX_STEPS

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "explore.py"
#: seconds a rejection may take: start-up on a loaded machine, far from the benchmark's work
TIMEOUT = 60

#: (the script's arguments, words its error line must contain)
CASES = [
    (["--lattice", "80x80"], ["--lattice", "three sizes"]),
    (["--lattice", "0x0x0"], ["--lattice", "'0x0x0'"]),
    (["--lattice", "80x80x10,axbxc"], ["--lattice", "NXxNYxNZ"]),
    (["--lattice", "100000x100000x1000"], ["--lattice", "100000x100000x1000", "memory"]),
    (["--repeats", "2"], ["--repeats", ">= 3"]),
    (["--steps", "0"], ["--steps", ">= 1"]),
    (["--steps", str(MAX_STEPS + 1)], ["--steps", f"<= {MAX_STEPS}"]),
    (["--every", "0"], ["--every", ">= 1"]),
    (["--steps", "5", "--every", "6"], ["--every", "<= 5", "--steps"]),
    (["--lattice"], ["--lattice", "expected one argument"]),
    (["--no-such-option"], ["unrecognized arguments", "--no-such-option"]),
]


@pytest.mark.parametrize(("args", "words"), CASES, ids=[" ".join(args) for args, _ in CASES])
def test_a_bad_option_is_one_line_and_exit_2_before_any_work(args, words, tmp_path):
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    run = subprocess.run([sys.executable, str(SCRIPT), "--no-browser", *args], capture_output=True, text=True,
                         timeout=TIMEOUT, cwd=work, env=dict(os.environ, TMPDIR=str(temp)))
    assert run.returncode == 2 and run.stdout == "", run.stderr
    (line,) = run.stderr.strip().splitlines()
    assert line.startswith("benchmarks/explore.py: error: "), line
    assert all(word in line for word in words), line
    assert snapshot(work) == {} and snapshot(temp) == {}


def test_the_research_scene_spreads_the_paper_scene_and_its_camera():
    from cavis.bench.stats import scaled_scene
    from cavis.scene import default_scene

    paper = default_scene()
    assert scaled_scene((80, 80, 10)) == paper
    big = scaled_scene((256, 256, 64))
    assert big.lattice.shape == (256, 256, 64)
    s = 256 / 80
    assert big.camera.focal_point == pytest.approx(tuple(s * v for v in paper.camera.focal_point))
    for mine, theirs in zip(big.seeding.control, paper.seeding.control, strict=True):
        assert mine.keyframes[0].position[:2] == pytest.approx(tuple(s * v for v in theirs.keyframes[0].position[:2]))
