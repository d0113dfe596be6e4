"""The README's Python examples run as written, each alone (a namespace of its own), and write what they say."""

import re
from pathlib import Path

import pytest

from cavis.gl import available_backends

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
def test_the_readme_python_blocks_run(tmp_path, monkeypatch):
    import numpy as np
    import imageio.v3 as iio

    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYVISTA_OFF_SCREEN", "true")
    for block in blocks:
        namespace = {}  # each block alone: a reader copies one
        exec(compile(block, str(README), "exec"), namespace)
    for name in ("cloud.png", "scene.png", "turned.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    scene, turned = (iio.imread(tmp_path / n).astype(int) for n in ("scene.png", "turned.png"))
    assert np.abs(scene - turned).mean() > 1  # the camera turned
    assert namespace["clouds"].sun_passes == 1
