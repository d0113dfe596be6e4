"""Phase functions: normalized over the sphere, HG(g=0) isotropic, forward peaked for g > 0."""

import numpy as np
import pytest
from scipy import integrate

from cavis.errors import CavisError
from cavis.render import optics


@pytest.mark.parametrize("kind", optics.PHASES)
@pytest.mark.parametrize("g", [-0.7, 0.0, 0.3, 0.9, 0.99])
def test_phase_integrates_to_one_over_the_sphere(kind, g):
    # integral over the sphere = 2 pi * integral over mu = cos(theta) in [-1, 1]
    value, _ = integrate.quad(lambda mu: optics.phase(mu, kind, g), -1.0, 1.0, points=[1.0 - 1e-3], limit=200)
    assert 2 * np.pi * value == pytest.approx(1.0, rel=1e-8)


def test_henyey_greenstein_at_zero_g_is_isotropic():
    mu = np.linspace(-1, 1, 101)
    np.testing.assert_allclose(optics.henyey_greenstein(mu, 0.0), optics.isotropic(mu), rtol=1e-15)


@pytest.mark.parametrize("kind", ["henyey-greenstein", "cornette-shanks"])
def test_positive_g_scatters_forward(kind):
    mu = np.linspace(-1, 1, 201)
    p = optics.phase(mu, kind, 0.6)
    assert p[-1] > p[0]
    assert np.all(np.diff(p[100:]) > 0)  # rising toward theta = 0
    assert np.all(np.isfinite(p)) and np.all(p > 0)


def test_phase_rejects_bad_input():
    with pytest.raises(CavisError, match="unknown phase"):
        optics.phase(0.0, "mie", 0.1)
    with pytest.raises(CavisError, match="g must be"):
        optics.phase(0.0, "henyey-greenstein", 1.0)


@pytest.mark.parametrize("g", [-0.5, 0.0, 0.3, 0.85, 0.95])
def test_the_mean_cosine_against_its_closed_forms(g):
    """g for Henyey-Greenstein, 3 g (4 + g^2) / (5 (2 + g^2)) for Cornette-Shanks, 0 isotropic."""
    from cavis.render.optics import mean_cosine
    from cavis.scene import Optics

    assert mean_cosine(Optics(phase="henyey-greenstein", g=g)) == pytest.approx(g, abs=1e-4)
    cs = 3 * g * (4 + g * g) / (5 * (2 + g * g))
    assert mean_cosine(Optics(phase="cornette-shanks", g=g)) == pytest.approx(cs, abs=1e-4)
    assert mean_cosine(Optics(phase="isotropic", g=g)) == 0.0
    # and against a plain quadrature in cos(theta)
    mu = np.linspace(-1.0, 1.0, 400001)
    direct = np.trapezoid(2 * np.pi * optics.phase(mu, "henyey-greenstein", g) * mu, mu)
    assert mean_cosine(Optics(phase="henyey-greenstein", g=g)) == pytest.approx(direct, abs=2e-4)
