"""The public API is discoverable: dir() lists what can be imported, lazily or not."""

import pytest


@pytest.mark.parametrize("module", ["cavis.render", "cavis.analysis"])
def test_dir_lists_every_lazy_name_and_each_imports(module):
    import importlib

    mod = importlib.import_module(module)
    names = set(dir(mod))
    assert set(mod.__all__) <= names
    for name in mod.__all__:
        assert getattr(mod, name) is not None, name


def test_renderer_classes_come_from_cavis_render_and_share_the_base():
    from cavis import render
    from cavis.render._base import Renderer

    for name in ("NumpyBillboardRenderer", "GroundTruthRenderer", "VTKBillboardRenderer"):
        assert issubclass(getattr(render, name), Renderer), name


def test_scene_and_automaton_have_short_reprs_that_tell_their_state():
    import cavis

    scene = cavis.default_scene()
    assert len(repr(scene)) < 200 and "80x80x10" in repr(scene) and "\n" not in repr(scene)
    ca = cavis.CloudAutomaton(scene=scene)
    ca.step(25)
    text = repr(ca)
    assert "t=25" in text and f"{int(ca.state()['cld'].sum())} cloud cells" in text
