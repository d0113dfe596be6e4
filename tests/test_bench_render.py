"""``cavis bench render --scattering multiple``: its reference is cached, and single scattering is its baseline."""

import numpy as np
import pytest

from cavis.bench.render import Config, mitsuba_reference, summary, summary_multiple, without_noise

from tests.render.helpers import blob_set, looking_at


def test_a_single_scattering_configuration_sets_the_scene_back_to_single():
    scene = looking_at((0.0, 0.0, 0.0), **{"optics.scattering": "multiple"})
    config = Config("auto", single=True)
    assert config.label == "auto (single)"
    assert config.apply(scene).optics.scattering == "single"
    assert Config("auto").apply(scene).optics.scattering == "multiple"


def test_the_summary_compares_the_default_with_single_scattering_in_numbers_only():
    rows = [{"config": "auto", "time_ms": 30.0, "rel_rmse": 0.2, "note": ""},
            {"config": "auto (single)", "time_ms": 20.0, "rel_rmse": 0.8, "note": ""}]
    lines = summary_multiple(rows)
    assert lines[0].endswith("relative RMSE 0.2000, 0.2000 without the reference's noise 0.0000")
    assert "time 1.50x single scattering's 20.0 ms" == lines[2]
    # the reference's own noise is taken out: sqrt(0.2^2 - 0.16^2) = 0.12
    lines = summary_multiple(rows, noise=0.16)
    assert "0.1200 without the reference's noise 0.1600" in lines[0]
    assert "0.7838 without the noise" in lines[1]
    assert not any(word in " ".join(lines) for word in ("goal", "met", "missed"))


def test_the_summary_gives_the_default_against_the_billboards_and_add_volume():
    rows = [{"config": "auto", "time_ms": 50.0, "rel_rmse": 0.04, "note": "drew with vtk"},
            {"config": Config("vtk").label, "time_ms": 40.0, "rel_rmse": 0.04, "note": ""},
            {"config": "pyvista add_volume", "time_ms": 100.0, "rel_rmse": 0.5, "note": ""}]
    lines = summary(rows)
    assert lines[0] == "default `auto` (drew with vtk): 50.0 ms, relative RMSE 0.0400"
    assert lines[1].startswith("time 1.25x the billboards'") and lines[2].startswith("add_volume: 100.0 ms")
    assert not any(word in " ".join(lines) for word in ("goal", "met", "missed"))
    assert summary(rows[1:]) == []


def test_an_error_within_the_reference_noise_is_zero():
    assert without_noise(0.1, 0.2) == 0.0 and without_noise(0.5, 0.3) == pytest.approx(0.4)
    assert without_noise(0.3, 0.0) == 0.3


def test_the_mitsuba_reference_is_rendered_once_per_seed_then_read(tmp_path):
    pytest.importorskip("mitsuba", reason="needs the extra: pip install 'cavis[mitsuba]'")
    balls = blob_set()
    scene = looking_at((8.0, 7.0, 3.0), distance=40.0, **{"camera.width": 8, "camera.height": 6,
                       "optics.scattering": "multiple", "render.spp": 4})
    first, seconds = mitsuba_reference(scene, balls, tmp_path)
    assert seconds is not None and len(first) == 2 and not np.array_equal(first[0], first[1])
    again, seconds = mitsuba_reference(scene, balls, tmp_path)
    assert seconds is None and all(np.array_equal(a, b) for a, b in zip(first, again))
    # another number of paths is another reference
    _, seconds = mitsuba_reference(scene.replace(**{"render.spp": 8}), balls, tmp_path)
    assert seconds is not None


@pytest.mark.slow
def test_a_report_that_fails_at_its_last_file_leaves_the_earlier_report_whole(tmp_path, monkeypatch):
    from cavis.bench import _report
    from cavis.cli import main

    from faults import snapshot

    args = ["bench", "render", "--out", str(tmp_path), "--scenes", "paper", "--quick", "--no-scaling",
            "--frames", "1", "--renderers", "numpy"]
    assert main(args) == 0
    report = {k: v for k, v in snapshot(tmp_path).items() if not k.startswith("cache")}
    assert {"report.md", "results.csv", "results.json", "pareto_paper.png", "images_paper.png"} <= set(report)
    text = (tmp_path / "report.md").read_text()
    assert "goal" not in text and "missed" not in text  # numbers only; benchmarks/goals.py judges them
    import json

    numbers = json.loads((tmp_path / "results.json").read_text())
    assert set(numbers["scenes"]) == {"paper"} and numbers["scenes"]["paper"]["width"] == 200
    assert numbers["rows"] and all(r["scene"] == "paper" and r["renderer"] == "numpy" for r in numbers["rows"])

    def full(path, rows):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(_report, "write_csv", full)  # after every figure of the second run is drawn
    assert main(args) == 1
    again = {k: v for k, v in snapshot(tmp_path).items() if not k.startswith("cache")}
    assert again == report  # no new figure beside the old tables, no temporary file
