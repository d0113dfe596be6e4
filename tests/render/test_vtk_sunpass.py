"""Bookkeeping of the GPU sun pass: reader layers and the billboards each render must draw."""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.render.sunview import SunView

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


def test_reader_layers_are_distinct_per_pixel_and_follow_the_key():
    from cavis.render._vtk.sunpass import reader_layers

    rng = np.random.default_rng(0)
    pixel = rng.integers(0, 5, 200)
    key = rng.permutation(200)
    layer = reader_layers(pixel, key)
    for p in range(5):
        mine = pixel == p
        by_key = np.argsort(key[mine])
        assert layer[mine][by_key].tolist() == list(range(mine.sum()))


def test_pixel_boxes_hold_every_covered_pixel_and_box_max_matches_brute_force():
    from cavis.render._vtk.sunpass import box_max, pixel_boxes

    rng = np.random.default_rng(1)
    radius, res = 1.3, 24
    centers = rng.uniform(-6, 6, (60, 3))
    frame = SunView.from_centers((0.3, -0.5, -0.8), centers, radius, res)
    i0, i1, j0, j1 = pixel_boxes(frame, centers, radius)
    a, b, _ = frame.coords(centers)
    ii, jj = np.meshgrid(np.arange(res), np.arange(res), indexing="ij")
    pa, pb = frame.pixel_center(ii.ravel(), jj.ravel())
    for k in range(len(centers)):
        covered = np.maximum(np.abs(pa - a[k]), np.abs(pb - b[k])) <= radius
        ci, cj = ii.ravel()[covered], jj.ravel()[covered]
        assert covered.any()
        assert np.all((ci >= i0[k]) & (ci <= i1[k]) & (cj >= j0[k]) & (cj <= j1[k]))
    width = int(max((i1 - i0).max(), (j1 - j0).max())) + 1
    image = np.where(rng.random((res, res)) < 0.1, rng.integers(0, 100, (res, res)), -1)
    brute = [image[j0[k]:j0[k] + width, i0[k]:i0[k] + width].max() for k in range(len(centers))]
    assert box_max(image, i0, j0, width).tolist() == brute


@pytest.mark.parametrize("width", [1, 2, 3, 5, 8, 13, 16, 17])
def test_window_max_matches_brute_force(width):
    from cavis.render._vtk.sunpass import box_max

    rng = np.random.default_rng(width)
    image = rng.integers(-1, 50, (19, 23))
    i0, j0 = rng.integers(0, 23, 40), rng.integers(0, 19, 40)
    padded = np.full((19 + width, 23 + width), -1)
    padded[:19, :23] = image
    brute = [padded[j:j + width, i:i + width].max() for i, j in zip(i0, j0)]
    assert box_max(image, i0, j0, width).tolist() == brute
