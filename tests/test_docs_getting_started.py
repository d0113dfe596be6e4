"""The getting-started page's scene loads and its Python blocks run as written, writing what they say."""

import re
from pathlib import Path

import pytest

from cavis.gl import available_backends

PAGE = Path(__file__).resolve().parents[1] / "docs" / "getting_started.md"


def test_the_first_scene_loads(tmp_path):
    import cavis

    (toml,) = re.findall(r"```toml\n(.*?)```", PAGE.read_text(), flags=re.S)
    (tmp_path / "scene.toml").write_text(toml)
    scene = cavis.load_scene(tmp_path / "scene.toml")
    assert scene.lattice.shape == (48, 48, 10) and len(scene.seeding.control) == 1


@pytest.mark.gl
@pytest.mark.slow
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
def test_the_first_render_and_plot_run(tmp_path, monkeypatch):
    import imageio.v3 as iio

    monkeypatch.chdir(tmp_path)
    namespace = {}
    for block in re.findall(r"```python\n(.*?)```", PAGE.read_text(), flags=re.S):
        exec(compile(block, str(PAGE), "exec"), namespace)
    assert iio.imread(tmp_path / "cloud.png").shape == (300, 400, 3)
    assert iio.imread(tmp_path / "cover.png").std() > 5
    assert namespace["table"]["cover"].iloc[-1] > 0.05  # clouds after 120 steps
