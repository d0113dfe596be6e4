"""``cavis bench explore --lattice``: checked like ``bench ca --sizes``, one line and exit 2 before any work."""

from __future__ import annotations

import pytest

from cavis.cli import main


@pytest.mark.parametrize("lattice, words", [
    ("80x80", ["--lattice", "three sizes"]),
    ("0x0x0", ["--lattice", "'0x0x0'"]),
    ("80x80x10,axbxc", ["--lattice", "NXxNYxNZ"]),
    ("100000x100000x1000", ["--lattice", "100000x100000x1000", "memory"]),
])
def test_a_bad_lattice_is_one_line_and_exit_2(capsys, lattice, words):
    code = main(["bench", "explore", "--no-browser", "--lattice", lattice])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    (line,) = err.strip().splitlines()
    assert all(word in line for word in words), line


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
