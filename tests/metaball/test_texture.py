"""Billboard textures (eqs. 8, 9) and the quantization rule."""

import numpy as np
import pytest
from scipy.integrate import quad

from cavis.errors import CavisError
from cavis.metaball import billboard_texture, chord_integral, field, quantize_q


def test_unit_texture_is_the_chord_integral_at_texel_centers():
    size, D, kappa = 16, 1.5, 0.8
    R, A = billboard_texture(size, D, kappa, levels=None)
    assert R.shape == A.shape == (size, size)
    # texel (row 5, col 11): center at x = -D + 11.5 * 2D/size, y = -D + 5.5 * 2D/size
    x, y = -D + 11.5 * 2 * D / size, -D + 5.5 * 2 * D / size
    s = np.hypot(x, y)
    ref = quad(lambda t: field(np.hypot(s, t), D), -D, D, epsabs=0, epsrel=1e-12, points=[0.0])[0]
    assert R[5, 11] == pytest.approx(ref, rel=1e-9)
    np.testing.assert_allclose(A, np.exp(-kappa * R), rtol=1e-15)


@pytest.mark.parametrize("size", [1, 2, 7, 32])
def test_radial_symmetry(size):
    R, A = billboard_texture(size, 2.0, 1.0, levels=None)
    for tex in (R, A):
        np.testing.assert_array_equal(tex, tex.T)
        np.testing.assert_array_equal(tex, tex[::-1, :])
        np.testing.assert_array_equal(tex, tex[:, ::-1])
        np.testing.assert_array_equal(tex, np.rot90(tex))


def test_center_value_and_corners():
    # odd size: the middle texel's center is the billboard's center
    D = 2.0
    R, A = billboard_texture(33, D, 1.0, levels=32)
    q_l = (np.arange(32) + 0.5) / 32
    np.testing.assert_allclose(R[:, 16, 16], q_l * chord_integral(0.0, D), rtol=1e-15)
    # corner texels lie outside the disc of radius D: clear
    assert np.all(R[:, 0, 0] == 0) and np.all(A[:, 0, 0] == 1)


def test_transmittance_range_and_monotone_in_q():
    for kappa in (0.0, 1.0, 300.0, 1e4):
        R, A = billboard_texture(20, 1.0, kappa, levels=8)
        assert R.shape == A.shape == (8, 20, 20)
        # A = exp(-kappa R) > 0 until kappa R passes ~745, where it underflows to exactly 0
        assert np.all(A <= 1) and np.all((A > 0) | (kappa * R > 700))
        assert np.all(np.diff(R, axis=0) >= 0)
        assert np.all(np.diff(A, axis=0) <= 0)
        assert np.all(np.diff(R, axis=0)[:, 10, 10] > 0)
    R, A = billboard_texture(20, 1.0, 0.0, levels=8)
    np.testing.assert_array_equal(A, 1.0)


def test_quantized_levels_scale_the_unit_texture():
    R1, _ = billboard_texture(12, 0.7, 2.0, levels=None)
    R, A = billboard_texture(12, 0.7, 2.0, levels=5)
    _, q_l = quantize_q(np.array([0.1, 0.3, 0.5, 0.7, 0.9]), 5)
    np.testing.assert_allclose(R, q_l[:, None, None] * R1, rtol=1e-15)
    np.testing.assert_allclose(A, np.exp(-2.0 * R), rtol=1e-15)


@pytest.mark.parametrize("levels", [1, 2, 5, 32, 1000])
def test_quantization_error_at_most_half_a_level(levels):
    q = np.concatenate([np.linspace(0, 1, 10001), np.nextafter(np.arange(levels + 1) / levels, 2), [1e-300, 1.0]])
    q = q[q <= 1]
    level, q_l = quantize_q(q, levels)
    assert level.min() >= 0 and level.max() <= levels - 1
    assert np.all(np.abs(q_l - q) <= 0.5 / levels * (1 + 1e-12))
    np.testing.assert_array_equal(q_l, (level + 0.5) / levels)
    assert np.all(np.diff(level[np.argsort(q)]) >= 0)  # monotone
    # every level is used by the q it stands for
    np.testing.assert_array_equal(quantize_q((np.arange(levels) + 0.5) / levels, levels)[0], np.arange(levels))


@pytest.mark.parametrize(
    "args, match",
    [
        ((0, 1.0, 1.0), "size"),
        ((2.5, 1.0, 1.0), "size"),
        ((8, 0.0, 1.0), "radius"),
        ((8, 1.0, -1.0), "kappa"),
        ((8, 1.0, np.inf), "kappa"),
        ((8, 1.0, 1.0, 0), "levels"),
    ],
)
def test_bad_texture_arguments(args, match):
    with pytest.raises(CavisError, match=match):
        billboard_texture(*args)


def test_bad_quantization_arguments():
    with pytest.raises(CavisError, match="levels"):
        quantize_q([0.5], 0)
    for bad in ([1.5], [-0.1], [np.nan]):
        with pytest.raises(CavisError, match=r"\[0, 1\]"):
            quantize_q(bad, 32)
