"""A render that could not run or finish is refused in one line naming its scene key, before any output exists.

Each case writes a scene into a fresh folder, runs ``cavis render`` (and
``cavis view`` where the scene is read there) in a subprocess with a
timeout and checks the exit code, the one stderr line naming the scene key,
no traceback, that the refusal comes within seconds and that nothing was
created, changed or left behind: no output folder. The same scene built in
Python is refused by :func:`cavis.render.make_renderer` and
:func:`cavis.pipeline.render_animation` with the same message.

The cases of issue 31: a light volume beyond the memory
(``render.volume_samples``), a march of too many samples
(``render.march_step``), Mitsuba's paths beyond what its variant traces in
minutes (``render.spp``), a depth beyond Mitsuba's int32
(``render.max_order``), an image beyond the memory (``camera``) and the
ground truth asked for multiple scattering (``render.renderer``).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import time
from types import SimpleNamespace

import pytest

from cavis.errors import CavisError
from cavis.limits import available_memory, machine_memory
from cavis.pipeline import render_animation
from cavis.render import make_renderer
from cavis.render.bounds import image_bytes
from cavis.scene import scene_from_dict
from faults import cavis, one_line, snapshot

#: seconds a refusal may take (a scene is read, Mitsuba chooses its variant; the work never starts)
QUICK = 20
#: the scalar variant: its speed is what ``render.spp`` is bounded by, whatever else is installed
SCALAR = {**os.environ, "CAVIS_MITSUBA_VARIANT": "scalar_rgb"}

needs_mitsuba = pytest.mark.skipif(importlib.util.find_spec("mitsuba") is None,
                                   reason="the Mitsuba renderer needs the extra: pip install 'cavis[mitsuba]'")


def _toml(value):
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def write(folder, values):
    """A scene file in ``folder`` with ``values`` (``{"render.renderer": "vtk", ...}``) over the defaults."""
    sections = {}
    for key, value in values.items():
        section, name = key.split(".")
        sections.setdefault(section, []).append(f"{name} = {_toml(value)}")
    path = folder / "scene.toml"
    path.write_text("".join(f"[{s}]\n" + "\n".join(lines) + "\n" for s, lines in sections.items()))
    return path


def run_carrying(folder, scene_file):
    """A run file in ``folder`` whose ``scene`` attribute is the text of ``scene_file`` (a run of one state)."""
    import cavis

    path = folder / "run.nc"
    ds = cavis.simulate(cavis.default_scene(), 0)
    ds.attrs["scene"] = scene_file.read_text()
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def refused(tmp_path, values, key, *, verb="render", env=None):
    """``cavis VERB`` of a scene of ``values`` exits 2 within :data:`QUICK` s, one line naming ``key``, and leaves nothing.

    A view reads the scene a run file carries: it gets a run whose scene is that of ``values``.
    """
    scene = write(tmp_path, values)
    if verb == "render":
        args = ("render", scene, "--out", tmp_path / "out", "--no-progress")
    else:
        args = ("view", run_carrying(tmp_path, scene), "--out", tmp_path / "out" / "v.png")
    before = snapshot(tmp_path)
    start = time.monotonic()
    run = cavis(*args, timeout=120, env=env)
    seconds = time.monotonic() - start
    line = one_line(run, 2, f"scene: {key}")
    assert seconds < QUICK, (seconds, line)
    assert not (tmp_path / "out").exists()
    assert snapshot(tmp_path) == before
    return line


def python_scene(values):
    """The scene of :func:`write`'s file, built in Python with ``dataclasses.replace`` (validated as it is made)."""
    scene = scene_from_dict({})
    parts = {}
    for key, value in values.items():
        section, name = key.split(".")
        parts.setdefault(section, {})[name] = None if value == "none" else value
    return dataclasses.replace(scene, **{s: dataclasses.replace(getattr(scene, s), **v) for s, v in parts.items()})


def python_refuses(tmp_path, values, line, *, upto=None):
    """The scene built in Python, or else ``make_renderer`` and ``render_animation`` of it, raise the CLI's
    ``line`` (up to ``upto``) and write nothing.

    A bad value is refused when the scene is made (issue 29); a render beyond its bounds when it starts.
    """
    message = line.removeprefix("cavis: error: ")
    if upto:
        message = message[: message.index(upto)]
    try:
        scene = python_scene(values)
    except CavisError as exc:
        assert str(exc).startswith(message)
        return
    for call in (lambda: make_renderer(scene), lambda: render_animation(scene, tmp_path / "py", progress=False)):
        with pytest.raises(CavisError) as caught:
            call()
        assert str(caught.value).startswith(message)
    assert not (tmp_path / "py").exists()


# ------------------------------------------------------------------ the light volume's memory
@pytest.mark.parametrize("renderer", ["numpy-march", "vtk-march", "auto"])
def test_a_light_volume_beyond_the_memory_is_refused_by_its_key(tmp_path, renderer):
    values = {"render.renderer": renderer, "render.volume_samples": 1000}
    line = refused(tmp_path, values, "render.volume_samples")
    assert "samples_per_cell" not in line and "1000 per D" in line
    python_refuses(tmp_path, values, line, upto=" needs about")


# ------------------------------------------------------------------ the march's samples
@pytest.mark.parametrize("renderer", ["numpy-march", "vtk-march", "auto"])
def test_a_march_step_of_more_samples_than_a_ray_takes_is_refused(tmp_path, renderer):
    values = {"render.renderer": renderer, "render.march_step": 1e-9}
    line = refused(tmp_path, values, "render.march_step")
    assert "a ray" in line
    python_refuses(tmp_path, values, line)


def test_a_numpy_march_of_too_many_samples_a_frame_is_refused(tmp_path):
    # 5905 samples a ray, within what a ray takes, but 7e8 a frame at 400x300: about 15 minutes
    values = {"render.renderer": "numpy-march", "render.march_step": 0.01}
    line = refused(tmp_path, values, "render.march_step")
    assert "a frame for the NumPy march" in line and "vtk-march" in line
    python_refuses(tmp_path, values, line)


# ------------------------------------------------------------------ Mitsuba
def test_a_mitsuba_depth_beyond_int32_is_refused(tmp_path):
    values = {"render.renderer": "mitsuba", "render.max_order": 2**63 - 1}
    line = refused(tmp_path, values, "render.max_order")
    assert "int32" in line
    python_refuses(tmp_path, values, line)


@needs_mitsuba
def test_mitsuba_paths_beyond_minutes_on_the_scalar_variant_are_refused(tmp_path, monkeypatch):
    values = {"render.renderer": "mitsuba", "render.spp": 2**20}
    line = refused(tmp_path, values, "render.spp", env=SCALAR)
    assert "scalar_rgb" in line and "render.max_order" in line
    monkeypatch.setenv("CAVIS_MITSUBA_VARIANT", "scalar_rgb")
    python_refuses(tmp_path, values, line, upto=" would take")


@needs_mitsuba
def test_every_order_at_128_paths_a_pixel_is_refused_on_the_scalar_variant(tmp_path):
    from cavis.render.mitsuba import MAX_FRAME_SECONDS, SCALAR_VERTICES_PER_CORE_SECOND, path_vertices

    values = {"render.renderer": "mitsuba", "render.max_order": "none", "render.spp": 128,
              "camera.width": 320, "camera.height": 240}
    if path_vertices(python_scene(values)) / (SCALAR_VERTICES_PER_CORE_SECOND * os.cpu_count()) <= MAX_FRAME_SECONDS:
        pytest.skip(f"{os.cpu_count()} cores trace this frame within {MAX_FRAME_SECONDS} s")
    line = refused(tmp_path, values, "render.spp", env=SCALAR)
    assert "render.max_order none" in line


@needs_mitsuba
def test_a_refused_mitsuba_render_on_a_local_cluster_leaves_no_folder(tmp_path):
    pytest.importorskip("distributed")
    scene = write(tmp_path, {"render.renderer": "mitsuba", "render.spp": 2**20})
    before = snapshot(tmp_path)
    run = cavis("render", scene, "--out", tmp_path / "out", "--workers", 1, "--no-progress", timeout=120, env=SCALAR)
    one_line(run, 2, "scene: render.spp")
    assert not (tmp_path / "out").exists() and snapshot(tmp_path) == before


# ------------------------------------------------------------------ the image's memory
@pytest.mark.parametrize("renderer", ["mitsuba", "numpy", "groundtruth", "vtk"])
def test_a_16384_square_image_beyond_the_memory_is_refused(tmp_path, renderer):
    values = {"render.renderer": renderer, "camera.width": 16384, "camera.height": 16384}
    image = SimpleNamespace(camera=SimpleNamespace(width=16384, height=16384), render=SimpleNamespace(renderer=renderer))
    if image_bytes(image) <= machine_memory():  # a scene of it is refused when it is made
        pytest.skip("this machine has the memory for the image")
    line = refused(tmp_path, values, "camera")
    assert "16384x16384" in line and renderer in line
    python_refuses(tmp_path, values, line, upto=" needs about")
    refused(tmp_path, values, "camera", verb="view")


def test_an_image_beyond_the_memory_available_now_is_refused_when_the_render_starts(tmp_path):
    # within the machine's memory (a scene of it is valid) but not within what is available now
    side = int((machine_memory() / (1536 + 64)) ** 0.5 * 0.99)
    values = {"render.renderer": "numpy", "camera.width": min(side, 16384), "camera.height": min(side, 16384)}
    scene = python_scene(values)
    if not available_memory() < image_bytes(scene) <= machine_memory():
        pytest.skip("no image size between the memory available now and the machine's")
    line = refused(tmp_path, values, "camera")
    assert "available now" in line


# ------------------------------------------------------------------ the scattering model
def test_the_ground_truth_is_refused_multiple_scattering(tmp_path):
    values = {"render.renderer": "groundtruth", "optics.scattering": "multiple"}
    line = refused(tmp_path, values, "render.renderer")
    assert "single scattering only" in line
    python_refuses(tmp_path, values, line)
    refused(tmp_path, values, "render.renderer", verb="view")


def test_a_view_reads_the_scene_as_a_render_does(tmp_path):
    refused(tmp_path, {"render.renderer": "mitsuba", "render.max_order": 2**63 - 1}, "render.max_order", verb="view")


def test_a_sky_lit_light_volume_is_budgeted_with_the_fields_it_holds():
    from cavis.render.bounds import volume_bytes
    from cavis.scene import default_scene

    march = default_scene().replace(**{"render.renderer": "numpy-march"})
    single, sky = volume_bytes(march), volume_bytes(march.replace(**{"optics.sky_light": True}))
    assert sky == volume_bytes(march.replace(**{"optics.scattering": "multiple"})) == 2 * single > 0
