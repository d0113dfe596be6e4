"""One home for defaults (issue 27) and validation at construction (issue 29).

A scene file starts from the paper's scene (``cavis/data/paper.toml``): every
key it leaves out takes the paper's value. A scene is validated when it is
made, in Python as from a file, with the same one-line message.
"""

import dataclasses
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.scene import (
    PAPER_TOML, ControlPoint, Keyframe, Lattice, Optics, Scene, default_scene, load_scene, scene_from_dict,
    scene_from_toml, scene_to_dict,
)

ROOT = Path(__file__).resolve().parents[1]


def readme_scene_text():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.search(r"Scenes are TOML.*?```toml\n(.*?)```", text, re.S)[1]


def assert_omitted_keys_are_the_papers(given, scene):
    """Every key of ``scene`` that ``given`` (plain data) leaves out has the paper's value."""
    paper, got = scene_to_dict(default_scene()), scene_to_dict(scene)
    assert set(got) == set(paper)
    for section, values in paper.items():
        if section not in given:
            assert got[section] == values, section
            continue
        for key, value in values.items():
            if key not in given[section]:
                assert got[section][key] == value, f"{section}.{key}"


def test_the_readme_scene_takes_the_papers_values_where_it_is_silent():
    text = readme_scene_text()
    scene = scene_from_toml(text)
    given = tomllib.loads(text)
    assert {"sun", "optics", "camera"}.isdisjoint(given)  # the case of the issue
    assert_omitted_keys_are_the_papers(given, scene)
    assert scene.sun.intensity == 35.0 and scene.optics.kappa == 0.4
    assert scene.camera == default_scene().camera


def test_a_lattice_alone_is_the_papers_scene_on_that_lattice():
    text = "[lattice]\nshape = [40, 40, 10]\n"
    scene = scene_from_toml(text)
    assert scene.lattice.shape == (40, 40, 10)
    assert_omitted_keys_are_the_papers(tomllib.loads(text), scene)
    assert scene == default_scene().replace(**{"lattice.shape": (40, 40, 10)})


def test_a_list_replaces_the_papers_whole():
    scene = scene_from_dict({"seeding": {"control": [{"position": [1, 2, 3], "radius": 4.0, "p_hum": 0.5}]}})
    assert len(scene.seeding.control) == 1
    assert scene.seeding.seed == default_scene().seeding.seed


def test_the_paper_scene_is_its_file_and_draws_with_auto():
    assert default_scene() == load_scene(PAPER_TOML) == scene_from_dict({})
    assert default_scene().render.renderer == "auto"
    assert tomllib.loads(PAPER_TOML.read_text())["render"]["renderer"] == "auto"


def _frames(scene, frames):
    from cavis.pipeline import FrameSource, Timeline, simulate_cld

    timeline = Timeline.from_scene(scene, max(frames) + 1)
    return FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)


def test_auto_draws_the_paper_scene_as_the_billboards_do():
    from cavis.render import make_renderer
    from cavis.render.image import to_srgb8

    auto = default_scene()
    vtk = auto.replace(**{"render.renderer": "vtk"})
    frames = (0, 1, 2)
    source = _frames(auto, frames)
    with make_renderer(auto) as a, make_renderer(vtk) as v:
        for frame in frames:
            balls = source.metaballs(frame)
            x, y = a.render(balls), v.render(balls)
            assert a.last.method == "vtk"
            assert to_srgb8(x).tobytes() == to_srgb8(y).tobytes(), frame
            assert np.array_equal(x, y), frame


def test_a_thick_copy_of_the_paper_scene_is_marched(tmp_path):
    from cavis.render.auto import estimate

    data = tomllib.loads(PAPER_TOML.read_text())
    text = PAPER_TOML.read_text().replace("kappa = 0.4", "kappa = 1.5")
    assert text != PAPER_TOML.read_text() and data["optics"]["kappa"] == 0.4
    path = tmp_path / "thick.toml"
    path.write_text(text)
    thick = load_scene(path)
    assert thick.optics.kappa == 1.5 and thick.render.renderer == "auto"
    assert estimate(thick, _frames(thick, (0,)).metaballs(0)).renderer == "vtk-march"


def test_the_readme_scene_renders_sensible_clouds():
    """Not black (the dataclasses' sun of 1 and kappa 1 gave a cloud median of 23/255), not clipped, not a slab."""
    from cavis.render import make_renderer
    from cavis.render.background import background_image
    from cavis.render.camera import EyeCamera
    from cavis.render.image import cloud_mask, to_srgb8

    scene = scene_from_toml(readme_scene_text()).replace(**{"camera.width": 160, "camera.height": 120})
    with make_renderer(scene) as renderer:
        image = renderer.render(_frames(scene, (0,)).metaballs(0))
    gray = to_srgb8(image).mean(axis=2)
    cloud = cloud_mask(image, background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun))
    assert 0.02 < cloud.mean() < 0.6  # clouds, not an empty sky or a slab across the view
    values = np.sort(gray[cloud])
    brightest = np.median(values[-max(1, values.size // 20):])
    assert 40 < brightest < 250
    assert 40 < np.median(values) < 250
    assert values.std() > 5  # shaded, not one uniform gray


BAD = [
    ("optics.kappa", -1.0),
    ("optics.g", 1.0),
    ("sun.elevation", 120.0),
    ("camera.width", 0),
    ("lattice.boundary", "torus"),
    ("lattice.shape", (0, 4, 4)),
    ("render.renderer", "fast"),
    ("render.march_step", 0.0),
    ("render.volume_samples", 0),
    ("metaball.radius", 0.0),
    ("animation.fps", 0),
    ("seeding.background", (0.0, 1.5, 0.0)),
]


@pytest.mark.parametrize("key, value", BAD)
def test_a_scene_built_in_python_is_refused_as_its_file_is(key, value):
    section, name = key.split(".")
    with pytest.raises(CavisError) as from_file:
        scene_from_dict({section: {name: list(value) if isinstance(value, tuple) else value}})
    message = str(from_file.value)
    assert "\n" not in message and section in message
    part = dataclasses.replace(getattr(default_scene(), section), **{name: value})
    for build in (lambda: Scene(**{section: part}),
                  lambda: dataclasses.replace(default_scene(), **{section: part}),
                  lambda: default_scene().replace(**{key: value})):
        with pytest.raises(CavisError) as built:
            build()
        assert str(built.value) == message


def test_a_bad_keyframe_is_named_by_its_sorted_index_in_python_too():
    late, early = Keyframe(step=10.0, p_act=-0.1), Keyframe(step=0.0)
    seeding = dataclasses.replace(default_scene().seeding, control=(ControlPoint((late, early)),))
    assert seeding.control[0].keyframes == (early, late)
    with pytest.raises(CavisError) as built:
        dataclasses.replace(default_scene(), seeding=seeding)
    with pytest.raises(CavisError) as loaded:
        scene_from_dict({"seeding": {"control": [{"keyframes": [{"step": 10, "p_act": -0.1}, {"step": 0}]}]}})
    assert str(built.value) == str(loaded.value) == "scene: seeding.control[0].keyframes[1].p_act: probability must be in [0, 1], got -0.1"


def test_replace_checks_the_scene_with_every_change_in_place():
    # scattering "multiple" with the ground truth is refused; changed together with the renderer it is not
    truth = default_scene().replace(**{"render.renderer": "groundtruth"})
    with pytest.raises(CavisError, match="single scattering only"):
        truth.replace(**{"optics.scattering": "multiple"})
    both = truth.replace(**{"optics.scattering": "multiple", "render.renderer": "vtk"})
    assert (both.optics.scattering, both.render.renderer) == ("multiple", "vtk")
    with pytest.raises(CavisError, match="metaball.radius"):
        default_scene().replace(lattice=Lattice(shape=(8, 8, 4), spacing=0.01))
    wide = default_scene().replace(lattice=Lattice(shape=(8, 8, 4), spacing=0.01), **{"metaball.radius": 0.2})
    assert wide.metaball.radius == 0.2


def test_the_dataclass_defaults_make_a_valid_scene():
    assert Scene().optics == Optics()  # the neutral parts: a scene built in Python starts there


def test_a_none_round_trips_where_the_paper_has_a_value():
    from cavis.scene import scene_to_toml

    nones = {"seeding.seed": None, "sun.color": None, "render.levels": None, "render.max_order": None}
    for key, value in nones.items():
        scene = default_scene().replace(**{key: value})
        assert scene_from_toml(scene_to_toml(scene)) == scene, key
    assert 'seed = "none"' in scene_to_toml(default_scene().replace(**{"seeding.seed": None}))
    colored = default_scene().replace(**{"sun.color": (1.0, 0.9, 0.8), "render.levels": 32})
    assert scene_from_toml(scene_to_toml(colored)) == colored
