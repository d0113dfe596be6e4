"""Wyvill's field function: the properties docs/method.md ('The continuous density') states."""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.metaball import field, field_integral
from scipy.integrate import quad


def expanded(r, D):
    """The paper's form, 1 - 22/9 a^2 + 17/9 a^4 - 4/9 a^6 (a < 1)."""
    a2 = (r / D) ** 2
    return np.where(a2 < 1, 1 - 22 / 9 * a2 + 17 / 9 * a2**2 - 4 / 9 * a2**3, 0.0)


@pytest.mark.parametrize("D", [0.3, 1.0, 2.0, 7.5])
def test_landmarks(D):
    assert field(0.0, D) == 1.0
    assert field(D / 2, D) == pytest.approx(0.5, abs=1e-15)
    assert field(D, D) == 0.0
    assert np.all(field([D * 1.0000001, 2 * D, 1e300], D) == 0.0)


def test_matches_paper_polynomial_and_is_monotone():
    D = 1.7
    r = np.linspace(0, 1.2 * D, 2001)
    f = field(r, D)
    np.testing.assert_allclose(f, expanded(r, D), rtol=0, atol=1e-15)
    assert np.all(np.diff(f) <= 0) and np.all(np.diff(f[r < D]) < 0)
    assert np.all((f >= 0) & (f <= 1))
    np.testing.assert_array_equal(field(-r, D), f)  # a distance: sign ignored


def test_derivative_continuous_at_rim():
    # f ~ (16/9) * (D - r)^2 / D^2 * ... : slope -> 0 from inside, 0 outside
    D = 2.0
    for eps in (1e-3, 1e-5, 1e-7):
        slope = (field(D, D) - field(D - eps, D)) / eps
        assert abs(slope) < 10 * eps
    # second-order behavior near the rim, computed accurately (no cancellation)
    eps = 1e-9
    u = (D - (D - eps)) * (D + D - eps) / D**2
    assert field(D - eps, D) == pytest.approx(u**2 * (5 + 4 * u) / 9, rel=1e-6)
    assert field(D - eps, D) > 0


def test_volume_integral_closed_form():
    D = 1.3
    ref = quad(lambda r: 4 * np.pi * r * r * expanded(r, D), 0, D, epsabs=0, epsrel=1e-13)[0]
    assert field_integral(D) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "x", None])
def test_bad_radius(bad):
    with pytest.raises(CavisError, match="radius"):
        field(0.5, bad)


def test_non_numeric_distance():
    with pytest.raises(CavisError, match="r must be"):
        field(np.array(["a"]), 1.0)
