"""The diffusion solve of multiple scattering: exact cases, conservation, resolution, direction."""

import numpy as np
import pytest

from cavis.render import diffusion
from cavis.render.diffusion import first_scattering, sun_fluence
from cavis.render.optics import mean_cosine
from cavis.scene import Optics

DOWN = np.array([0.0, 0.0, -1.0])
R = 2.0  # the metaball radius D the solves assume


def _phi(rho, spacing, depth, optics):
    return sun_fluence(rho, spacing, depth, DOWN, optics, R)


def _optics(kappa=1.0, albedo=1.0, g=0.0, phase="henyey-greenstein"):
    return Optics(kappa=kappa, albedo=albedo, g=g, phase=phase)


def _blob(n=33, spacing=0.5, width=2.0):
    """A Gaussian of density on an n^3 grid (centered), and its sun depth for light traveling down (-z)."""
    x = (np.arange(n) - (n - 1) / 2) * spacing
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    rho = np.exp(-(X**2 + Y**2 + Z**2) / (2 * width**2))
    # depth toward the sun (+z): the density integrated above each point, by the trapezoid rule
    above = np.cumsum(rho[:, :, ::-1], axis=2)[:, :, ::-1] * spacing - 0.5 * spacing * rho
    return rho, above


def _operator_balance(rho, spacing, depth, optics):
    """Light in (the first scattering) and out (outer faces, absorption, leak) of the discrete solution."""
    phi = _phi(rho, spacing, depth, optics)
    kappa, omega = optics.kappa, optics.albedo
    sigma_t = kappa * rho
    sigma_tr = sigma_t * (1 - optics.g * omega)
    floor = diffusion.BOUNDARY / R
    outside = np.clip(1 - rho / diffusion.EDGE, 0, 1)
    coefficient = 1 / (3 * np.minimum(np.maximum(sigma_tr, np.maximum(outside, 1e-3) * floor),
                                      diffusion.CELL_DEPTH / spacing))
    loss = sigma_t * (1 - omega) + diffusion.LEAK * outside * np.maximum(floor - sigma_tr, 0)
    out = np.sum(loss * phi) * spacing**3
    for axis in range(3):
        for end in (0, -1):
            edge = np.take(phi, end, axis=axis), np.take(coefficient, end, axis=axis)
            out += np.sum(edge[0] / (spacing / (2 * edge[1]) + 2)) * spacing**2
    source = omega * np.sum(first_scattering(rho, spacing, depth, kappa)) * spacing**3
    return phi, source, out


def test_an_infinite_absorbing_medium_holds_its_source_over_its_absorption():
    """Uniform source Q0 and absorption sigma_a, far from any boundary: phi = Q0 / sigma_a."""
    n, spacing = 41, 0.5
    rho = np.ones((n, n, n))
    depth = np.zeros_like(rho)  # the sun reaches every point unattenuated
    optics = _optics(kappa=2.0, albedo=0.5)
    phi = _phi(rho, spacing, depth, optics)
    q0 = 0.5 * first_scattering(rho, spacing, depth, 2.0)[0, 0, 0]
    assert phi[n // 2, n // 2, n // 2] == pytest.approx(q0 / (2.0 * 0.5), rel=1e-3)
    assert phi[0, n // 2, n // 2] < 0.8 * phi[n // 2, n // 2, n // 2]  # and less near the edges, where light leaves


@pytest.mark.parametrize("albedo, g, rel", [(1.0, 0.0, 1e-3), (0.9, 0.3, 1e-3), (1.0, 0.85, 3e-2)])
def test_the_light_taken_in_leaves_or_is_absorbed(albedo, g, rel):
    """Conservation of the discrete solution: the first scattering's light equals the losses and the outflow.

    A strongly forward source drives the P1 fluence slightly negative upstream;
    the solve returns it clipped at 0, which adds about 2 % there.
    """
    rho, depth = _blob()
    phi, source, out = _operator_balance(rho, 0.5, depth, _optics(kappa=3.0, albedo=albedo, g=g))
    assert np.all(phi >= 0) and phi.max() > 0
    assert out == pytest.approx(source, rel=rel)


def test_refining_the_grid_keeps_the_fluence():
    """A discretization of one equation: spacing 0.5 and 0.25 give the same fluence where a cell is thin."""
    coarse_rho, coarse_depth = _blob(n=33, spacing=0.5)
    fine_rho, fine_depth = _blob(n=65, spacing=0.25)
    optics = _optics(kappa=0.5, g=0.3)
    coarse = _phi(coarse_rho, 0.5, coarse_depth, optics)
    fine = _phi(fine_rho, 0.25, fine_depth, optics)[::2, ::2, ::2]
    inner = coarse_rho > 0.2
    assert np.abs(fine - coarse)[inner].max() < 0.05 * coarse[inner].max()


def test_forward_scattering_carries_the_light_along_the_sun():
    rho, depth = _blob()
    z = np.arange(rho.shape[2])
    centroid = []
    for g in (-0.5, 0.0, 0.5, 0.85):
        phi = _phi(rho, 0.5, depth, _optics(kappa=1.0, g=g))
        centroid.append(np.sum(phi.sum(axis=(0, 1)) * z) / phi.sum())
    assert np.all(np.diff(centroid) < 0)  # deeper (toward -z, the light's direction of travel) as g grows
    phi = _phi(rho, 0.5, depth, _optics(kappa=1.0, g=0.5))
    np.testing.assert_allclose(phi, phi[::-1, :, :], rtol=1e-3, atol=1e-6 * phi.max())  # symmetric across x
    np.testing.assert_allclose(phi, np.transpose(phi, (1, 0, 2)), rtol=1e-3, atol=1e-6 * phi.max())  # x <-> y


def test_no_scattering_no_fluence():
    rho, depth = _blob(n=9)
    for optics in (_optics(kappa=0.0), _optics(albedo=0.0)):
        assert np.all(_phi(rho, 0.5, depth, optics) == 0)
    assert np.all(sun_fluence(np.zeros((5, 5, 5)), 0.5, np.zeros((5, 5, 5)), DOWN, _optics(), R) == 0)


def test_a_thin_cloud_scales_with_kappa_and_an_isotropic_phase_ignores_g():
    rho, depth = _blob()
    thin = [_phi(rho, 0.5, depth, _optics(kappa=k)).max() for k in (1e-3, 1e-4)]
    assert thin[1] / thin[0] == pytest.approx(0.1, rel=1e-2)
    iso = _optics(phase="isotropic", g=0.9)
    np.testing.assert_array_equal(_phi(rho, 0.5, depth, iso), _phi(rho, 0.5, depth, _optics(phase="isotropic", g=0.0)))


def test_a_cell_takes_in_no_more_than_the_light_entering_it():
    spacing = 0.5
    rho = np.array([1e-4, 1.0, 10.0, 1e3, 1e6])
    depth = rho * spacing / 2  # each cell's top at the cloud's top
    taken = first_scattering(rho, spacing, depth, kappa=1.0)
    assert np.all(taken <= 1.0 / spacing) and taken[-1] == pytest.approx(1.0 / spacing)
    assert np.all(np.diff(taken) >= 0)
    assert taken[0] == pytest.approx(1e-4, rel=1e-3)  # kappa rho exp(-kappa tau) where the cell is thin
    deep = first_scattering(np.full(3, 1.0), spacing, np.array([1.0, 10.0, 800.0]), kappa=1.0)
    assert deep[0] == pytest.approx(np.exp(-1.0), rel=0.05) and np.isfinite(deep).all() and deep[-1] == 0.0


def test_a_solve_that_runs_out_of_iterations_says_so(monkeypatch):
    rho, depth = _blob()
    monkeypatch.setattr(diffusion, "MAX_ITERATIONS", 2)
    with pytest.warns(RuntimeWarning, match="stopped after 2 iterations"):
        phi = _phi(rho, 0.5, depth, _optics(kappa=3.0))
    assert np.all(np.isfinite(phi)) and np.all(phi >= 0)


def test_ficks_flux_leaves_the_cloud_through_every_face_and_keeps_the_p1_radiance_positive():
    """J = -D grad phi of the solve: up out of the lit top, down out of the base, outward at the sides, |J| <= phi / 3."""
    rho, depth = _blob()
    optics = _optics(kappa=2.0, g=0.85)
    phi = _phi(rho, 0.5, depth, optics)
    flux = diffusion.fick_flux(phi, rho, 0.5, optics, R)
    assert flux.shape == phi.shape + (3,) and np.all(np.isfinite(flux))
    assert np.all(np.linalg.norm(flux, axis=-1) <= phi / 3 * (1 + 1e-12))
    c = phi.shape[0] // 2
    lit = np.flatnonzero(phi[c, c] > 1e-2 * phi.max())
    column, row = flux[c, c, :, 2], flux[:, c, c, 0]
    assert column[lit[-1]] > 0 > column[lit[0]]  # the top reflects, the base transmits
    across = np.flatnonzero(phi[:, c, c] > 1e-2 * phi.max())
    assert row[across[0]] < 0 < row[across[-1]]
    # where the fluence is linear the flux is Fick's exactly (central differences), below the bound
    linear = np.broadcast_to(1.0 + 0.01 * np.arange(9.0)[None, None, :], (9, 9, 9))
    # inside the cloud (rho 0.5 > EDGE) sigma_tr is not held: D = 1 / (3 kappa rho (1 - g))
    exact = -0.01 / 0.5 / (3 * optics.kappa * 0.5 * (1 - mean_cosine(optics)))
    j = diffusion.fick_flux(linear, np.full((9, 9, 9), 0.5), 0.5, optics, R)
    np.testing.assert_allclose(j[..., 2], exact, rtol=1e-12)
    np.testing.assert_array_equal(j[..., :2], 0.0)
    assert not diffusion.fick_flux(np.zeros((4, 4, 1)), np.ones((4, 4, 1)), 0.5, optics, R).any()  # a flat grid
