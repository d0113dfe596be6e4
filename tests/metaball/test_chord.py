"""Closed-form chord integrals against adaptive quadrature of the field."""

import numpy as np
import pytest
from scipy.integrate import quad

from cavis.errors import CavisError
from cavis.metaball import chord_integral, field, field_integral, partial_chord_integral


def integrand(s, D):
    """f along a line at distance s, with u computed without cancellation (independent of chord.py)."""
    w = (D - s) * (D + s)

    def f(x):
        u = (w - x * x) / (D * D)
        return u * u * (5 + 4 * u) / 9 if u > 0 else 0.0

    return f, np.sqrt(w)


def reference(s, D, t=None):
    f, L = integrand(s, D)
    hi = L if t is None else min(max(t, -L), L)
    if hi <= -L:
        return 0.0
    return quad(f, -L, hi, epsabs=0, epsrel=1e-13, limit=200)[0]


RIM = [0.0, 0.1, 0.5, 0.9, 0.99, 1 - 1e-3, 1 - 1e-4, 1 - 1e-5, 1 - 1e-6]


@pytest.mark.parametrize("D", [0.7, 2.0])
@pytest.mark.parametrize("frac", RIM)
def test_full_chord_vs_quadrature(D, frac):
    s = D * frac
    assert chord_integral(s, D) == pytest.approx(reference(s, D), rel=1e-10, abs=0)


@pytest.mark.parametrize("frac", RIM)
@pytest.mark.parametrize("tau", [-0.9, -0.5, -0.1, 0.0, 0.3, 0.77, 0.999])
def test_partial_chord_vs_quadrature(frac, tau):
    D = 1.6
    s = D * frac
    t = tau * np.sqrt((D - s) * (D + s))
    assert partial_chord_integral(s, t, D) == pytest.approx(reference(s, D, t), rel=1e-10, abs=0)


def test_rim_scaling_has_no_cancellation():
    # chord ~ D w^(5/2) (16/27 + ...) with w = (D^2 - s^2)/D^2 -> 0: the ratio stays exact
    D = 1.0
    s = D - np.logspace(-14, -4, 11)
    eps = D - s  # exact (Sterbenz), unlike the logspace values
    w = eps * (2 * D - eps) / D**2
    ratio = chord_integral(s, D) / (D * w**2.5 * (16 / 27 + 128 / 315 * w))
    np.testing.assert_allclose(ratio, 1.0, rtol=1e-14)
    assert np.all(chord_integral(s, D) > 0)


def test_partial_limits_and_clamping():
    D = 2.0
    s = np.array([0.0, 0.5, 1.5, 1.999])
    L = np.sqrt(D * D - s * s)
    full = chord_integral(s, D)
    np.testing.assert_allclose(partial_chord_integral(s, L, D), full, rtol=1e-12)  # exit point
    np.testing.assert_array_equal(partial_chord_integral(s, L * (1 + 1e-9), D), full)
    np.testing.assert_array_equal(partial_chord_integral(s, 10 * D, D), full)  # after exit
    assert np.all(np.abs(partial_chord_integral(s, -L, D)) <= 1e-12 * full)  # entry
    np.testing.assert_array_equal(partial_chord_integral(s, -L * (1 + 1e-9), D), 0.0)
    np.testing.assert_array_equal(partial_chord_integral(s, -10 * D, D), 0.0)  # before entry
    # symmetry: from entry to t plus from entry to -t is the whole chord
    t = 0.37 * L
    np.testing.assert_allclose(partial_chord_integral(s, t, D) + partial_chord_integral(s, -t, D), full, rtol=1e-14)
    np.testing.assert_allclose(partial_chord_integral(s, 0.0, D), full / 2, rtol=1e-15)


def test_outside_the_ball_is_zero():
    D = 1.5
    assert chord_integral([1.5, 2.0, 1e9], D).tolist() == [0.0, 0.0, 0.0]
    assert partial_chord_integral([1.5, 3.0], [0.0, 1.0], D).tolist() == [0.0, 0.0]


def test_derivative_in_t_is_the_field():
    D = 1.3
    rng = np.random.default_rng(7)
    s = rng.uniform(0, D * 0.999, 200)
    L = np.sqrt(D * D - s * s)
    t = rng.uniform(-0.98, 0.98, 200) * L
    h = 1e-5 * L
    deriv = (partial_chord_integral(s, t + h, D) - partial_chord_integral(s, t - h, D)) / (2 * h)
    np.testing.assert_allclose(deriv, field(np.hypot(s, t), D), rtol=1e-7, atol=1e-12)


def test_broadcasting():
    D = 1.0
    s = np.linspace(0, 1, 5)[:, None]
    t = np.linspace(-1, 1, 7)[None, :]
    out = partial_chord_integral(s, t, D)
    assert out.shape == (5, 7)
    np.testing.assert_array_equal(out[:, 3], partial_chord_integral(s[:, 0], 0.0, D))


def test_chords_integrate_to_the_volume_integral():
    # the field integrated over all lines (area element 2 pi s ds) is the field's volume integral
    D = 1.9
    total = quad(lambda s: 2 * np.pi * s * chord_integral(s, D), 0, D, epsabs=0, epsrel=1e-13)[0]
    assert total == pytest.approx(field_integral(D), rel=1e-12)


def test_bad_input():
    with pytest.raises(CavisError, match="radius"):
        chord_integral(0.0, -1)
    with pytest.raises(CavisError, match="radius"):
        partial_chord_integral(0.0, 0.0, np.nan)
    with pytest.raises(CavisError, match="t must be"):
        partial_chord_integral(0.0, "a", 1.0)
