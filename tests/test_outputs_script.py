"""``benchmarks/outputs.py``: the scenes it renders and its comparison of two sets of outputs.

The script itself renders for minutes; these tests check its parts that
decide what a comparison shows, without rendering.
"""

import json
import tomllib

import pytest
from benchmark_scripts import BENCHMARKS, load_script

from cavis.scene import default_scene, scene_from_toml, scene_to_toml


@pytest.fixture(scope="module")
def outputs():
    return load_script("outputs", BENCHMARKS)


@pytest.mark.parametrize("name", ["base", "multi", "sky", "thick", "backlit", "filmic"])
def test_each_variant_is_the_small_paper_scene_with_its_changes_and_no_other(outputs, name):
    text = outputs.small_scene(outputs.VARIANTS[name])
    scene = scene_from_toml(text)
    paper = default_scene()
    expected = {"camera.width": 160, "camera.height": 120, "animation.duration": 0.125}
    for table, key, value in outputs.VARIANTS[name]:
        expected[f"{table}.{key}"] = tomllib.loads(f"v = {value}")["v"]
    assert scene == paper.replace(**expected)
    assert round(scene.animation.duration * scene.animation.fps) == 3


def test_the_variants_differ_from_each_other(outputs):
    scenes = [scene_from_toml(outputs.small_scene(changes)) for changes in outputs.VARIANTS.values()]
    assert len({scene_to_toml(s) for s in scenes}) == len(scenes)


def test_a_comparison_names_what_differs_is_missing_or_is_new(outputs):
    old = {"a.png": "1", "b.csv": "2", "c.nc": "3"}
    assert outputs.compare(old, dict(old)) == []
    new = {"a.png": "1", "b.csv": "9", "d.txt": "4"}
    assert outputs.compare(old, new) == ["differs: b.csv", "missing: c.nc", "new: d.txt"]


def test_the_digests_cover_every_file_but_the_lock(outputs, tmp_path):
    (tmp_path / "r" / "frames").mkdir(parents=True)
    (tmp_path / "r" / "frames" / "frame_00000.png").write_bytes(b"png")
    (tmp_path / "r" / ".cavis-lock").write_text("12345")
    (tmp_path / "run.nc").write_bytes(b"nc")
    table = outputs.digests(tmp_path)
    assert set(table) == {"r/frames/frame_00000.png", "run.nc"}
    (tmp_path / "run.nc").write_bytes(b"nc!")
    assert outputs.compare(table, outputs.digests(tmp_path)) == ["differs: run.nc"]


def test_compare_exits_1_on_a_difference_and_0_on_none(outputs, tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"x.png": "1"}))
    b.write_text(json.dumps({"x.png": "1"}))
    assert outputs.main(["--compare", str(a), str(b)]) == 0
    assert "the same 1 outputs" in capsys.readouterr().out
    b.write_text(json.dumps({"x.png": "2"}))
    assert outputs.main(["--compare", str(a), str(b)]) == 1
    assert "differs: x.png" in capsys.readouterr().out
