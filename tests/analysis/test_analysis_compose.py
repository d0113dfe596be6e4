"""Composite views, series montage and animation, and the statistics plots."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from cavis.analysis import palette
from cavis.errors import CavisError

from .runs import run_of

STATES = palette.STATES


def block_state(shape=(8, 6, 3), cloudy=True):
    state = {n: np.zeros(shape, bool) for n in STATES}
    if cloudy:
        state["cld"][2:6, 1:5, 0:3] = True
    return state


def count_color(image, color):
    return int(np.count_nonzero(np.all(image == np.array(color), axis=-1)))


@pytest.mark.gl
def test_view_lays_out_panels_and_draws_each(tmp_path):
    from cavis.analysis.panels import view

    state = block_state()
    state["hum"][:, :, 1] = True
    out = tmp_path / "view.png"
    image = view(run_of(state), slices=["z=1"], layout="variables", threshold=True, iso=[0.5],
                 panel_size=(200, 150), out=out)
    assert image.shape == (300, 800, 3)  # 4 slice panels, then voxels and isosurface below
    assert np.array_equal(iio.imread(out), image)
    panels = [image[r * 150:(r + 1) * 150, c * 200:(c + 1) * 200] for r in range(2) for c in range(4)]
    hum, act, cld, ext, voxels, iso, empty, _ = panels
    # the whole slice (48 cells) is humid; 16 of its cells are cloud; act shows in the legend only
    n_hum, n_act, n_cld = (count_color(p, palette.COLORS[n]) for p, n in ((hum, "hum"), (act, "act"), (cld, "cld")))
    assert n_act < 400  # only the legend swatch (15 x 15)
    assert n_cld > 1500  # 16 cells of about 12 x 12
    assert n_hum - n_act > 2.5 * (n_cld - n_act)  # 48 cells against 16, each with one swatch
    for panel in (voxels, iso):  # something drawn in the 3-d panels
        assert np.count_nonzero(np.any(panel != 255, axis=-1)) > 1000
    assert np.all(empty == 255)


def test_view_refuses_bad_requests():
    from cavis.analysis.panels import build_view

    state = run_of(block_state())
    with pytest.raises(CavisError, match="nothing to show"):
        build_view(state)
    with pytest.raises(CavisError, match="layout"):
        build_view(state, slices=["z=0"], layout="grid")
    with pytest.raises(CavisError, match="isosurface method"):
        build_view(state, iso=[0.3], iso_method="dual")


@pytest.mark.gl
def test_montage_shows_each_state_in_its_panel():
    from cavis.analysis.series import montage

    states = [block_state(cloudy=False), block_state()]
    (image,) = montage(run_of(states, steps=[0, 7]), index=1, panel_size=(200, 150), columns=2)
    left, right = image[:, :200], image[:, 200:]
    assert count_color(left, palette.COLORS["cld"]) < 400  # legend swatch only
    assert count_color(right, palette.COLORS["cld"]) > 2000


@pytest.mark.gl
def test_animation_has_one_frame_per_state(tmp_path):
    from cavis.analysis.series import animate

    states = [block_state(cloudy=False), block_state(), block_state(cloudy=False)]
    out = tmp_path / "slices.gif"
    assert animate(run_of(states), out, index=1, panel_size=(160, 120)) == 3
    frames = iio.imread(out)[..., :3].astype(int)
    assert frames.shape[0] == 3
    near_cld = [np.count_nonzero(np.abs(f - palette.COLORS["cld"]).sum(axis=-1) < 12) for f in frames]
    assert near_cld[1] > 500 > max(near_cld[0], near_cld[2])
    with pytest.raises(CavisError, match="gif"):
        animate(run_of(states[:1]), tmp_path / "x.avi")
