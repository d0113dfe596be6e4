"""Histories: one long-lived VTK renderer fed different metaball sets in turn.

A frame must depend on its input alone. Each image of a sequence drawn by one
renderer is compared with a fresh renderer's image of the same set and with
the NumPy reference, for every sun pass and for the textured billboards.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet

from .helpers import blob_set, clear_set_caches, looking_at, single

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

#: name -> scene overrides of the configurations under test
CONFIGS = {
    "exact": {},
    "paper-after": {"render.sun_pass": "paper"},
    "paper-before": {"render.sun_pass": "paper", "render.sun_read": "before"},
    "slabs": {"render.sun_pass": "slabs", "render.slabs": 4},
    "textured": {"render.levels": 16, "render.texture_size": 16},
    "multiple": {"optics.scattering": "multiple"},  # per-set fields: the diffusion, sizes, column depths
}


def _sets():
    """Sets of different sizes and contents on one lattice, in an order that grows and shrinks."""
    small = blob_set((12, 10, 5), fraction=0.08, seed=3)
    large = blob_set((12, 10, 5), fraction=0.45, seed=4)
    middle = blob_set((12, 10, 5), fraction=0.25, seed=9)
    one = single(radius=small.radius, q=0.9, center=tuple(large.centers.mean(axis=0)))
    return [
        ("small", small),
        ("large", large),  # grows past the first set's count (same buffers)
        ("small again", small),
        ("between", MetaballSet.interpolate(small, large, 0.4)),
        ("empty", MetaballSet.empty(small.radius)),
        ("middle", middle),
        ("one", one),
        ("large again", large),
        ("between other", MetaballSet.interpolate(large, middle, 0.7)),
    ]


@pytest.fixture(scope="module")
def sets():
    return _sets()


def _scene(overrides):
    center = tuple(blob_set((12, 10, 5), fraction=0.45, seed=4).centers.mean(axis=0))
    values = {"camera.width": 40, "camera.height": 30, "render.sun_resolution": 64, **overrides}
    return looking_at(center, distance=24.0, direction=(0.3, 1.0, -0.25), **values)


@pytest.mark.slow
@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_each_frame_of_a_history_equals_a_fresh_render(config, sets):
    from cavis.render.billboard import NumpyBillboardRenderer
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc = _scene(CONFIGS[config])
    reference = NumpyBillboardRenderer(sc)
    with VTKBillboardRenderer(sc) as long_lived:
        history = [long_lived.render(balls).copy() for _, balls in sets]
    for (name, balls), image in zip(sets, history):
        clear_set_caches()
        with VTKBillboardRenderer(sc) as fresh:
            alone = fresh.render(balls)
        np.testing.assert_allclose(image, alone, atol=1e-6, rtol=0, err_msg=f"{config}: {name}")
        np.testing.assert_allclose(image, reference.render(balls), atol=1e-3, rtol=0, err_msg=f"{config}: {name}")
    sky = history[4]
    assert all(np.abs(img - sky).max() > 0.01 for i, img in enumerate(history) if i != 4)  # clouds in view


def test_the_sun_pass_of_a_history_equals_a_fresh_one(sets):
    """The light E itself, through the GPU paper pass's varying batch sizes."""
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc = _scene(CONFIGS["paper-after"])
    with VTKBillboardRenderer(sc) as long_lived:
        history = [long_lived.sun_light(balls) for _, balls in sets]
    for (name, balls), light in zip(sets, history):
        with VTKBillboardRenderer(sc) as fresh:
            np.testing.assert_allclose(light, fresh.sun_light(balls), atol=1e-6, rtol=0, err_msg=name)
