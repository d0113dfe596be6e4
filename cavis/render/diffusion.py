"""The diffusion of sunlight through a cloud: the fluence of the light scattered at least once.

:func:`sun_fluence` solves the diffusion (P1) equation with the first scattering as its source
(each cell's ``Q0`` the light the beam loses across it, :func:`first_scattering`), per unit sun
irradiance on a regular grid: 7-point finite volumes, conjugate gradients with a Jacobi
preconditioner (docs/method.md, 'Multiple scattering', has the equation and its references).

Outside the cloud light streams away rather than diffusing. The grid replaces that by a lossy
medium: a point is outside by ``m = 1 - rho / EDGE`` (0 inside, where the density is at least
``EDGE``, a lone metaball's center being 1), and there, where the transport coefficient sigma_tr
falls below ``m BOUNDARY / D`` (D the metaball radius), the diffusion coefficient is that of
``m BOUNDARY / D`` and the light is absorbed at ``LEAK m`` times the shortfall of sigma_tr below
``BOUNDARY / D``. Inside the cloud nothing is lost however thin it is: a wide layer of small
sigma_tr holds its light until it leaves through its faces, as the exact slabs of
tests/render/test_slab_transport.py do. For a layer of loss sigma and diffusion coefficient 1 / (3 sigma)
the fluence falls as exp(-sqrt(3) sigma z), so the cloud sees the mixed (Robin) boundary
``phi + z_b d(phi)/dn = 0`` with z_b of the order of 1 / sigma_tr, the classical condition,
whatever the layer's loss. The grid's outer faces hold Marshak's condition ``J = phi / 2``, and a
grid spacing holds at most ``CELL_DEPTH`` transport mean free paths. ``BOUNDARY``, ``LEAK``,
``CELL_DEPTH`` and ``EDGE`` were fitted with the other parameters of :mod:`cavis.render.multiple`.
:func:`fick_flux` is the net flux of the same light, which gives its radiance a direction.
"""

from __future__ import annotations

import warnings

import numpy as np

from .optics import mean_cosine

#: the transport coefficient, per metaball radius D, below which a point counts as outside the cloud
BOUNDARY = 2.0
#: the loss outside the cloud, per unit of the transport coefficient's shortfall
LEAK = 0.65
#: the density (a lone metaball's center is 1) at and above which a point is inside the cloud (no loss)
EDGE = 0.3
#: the most transport mean free paths a grid spacing holds (see the module docstring)
CELL_DEPTH = 1.3
#: relative residual at which the conjugate gradients stop
TOLERANCE = 1e-4
#: the most conjugate-gradient iterations
MAX_ITERATIONS = 2000


def sun_fluence(density, spacing, sun_depth, direction, optics, radius):
    """The fluence phi of the scattered sunlight per unit sun irradiance, on a grid.

    Parameters
    ----------
    density : numpy.ndarray
        (Px, Py, Pz) rho on a regular grid.
    spacing : float
        The grid's spacing (world units).
    sun_depth : numpy.ndarray
        (Px, Py, Pz) optical depth per unit kappa toward the sun.
    direction : array_like
        The sunlight's direction of travel (unit).
    optics : cavis.scene.Optics
        kappa, the albedo omega and the phase function.
    radius : float
        The metaball radius D, the scale of ``BOUNDARY / D`` (module docstring).

    Returns
    -------
    numpy.ndarray
        (Px, Py, Pz) float64, >= 0; zero where kappa or the albedo is 0.
    """
    rho = np.maximum(np.asarray(density, dtype=np.float64), 0.0)
    h = float(spacing)
    kappa, omega, g = float(optics.kappa), float(optics.albedo), mean_cosine(optics)
    if kappa <= 0 or omega <= 0 or rho.size == 0 or not np.any(rho > 0):
        return np.zeros(rho.shape)
    sigma_t = kappa * rho
    sigma_tr = sigma_t * (1.0 - g * omega)
    floor = BOUNDARY / float(radius)
    outside = _outside(rho)
    diffusivity = _diffusivity(sigma_tr, outside, h, radius)
    loss = sigma_t * (1.0 - omega) + LEAK * outside * np.maximum(floor - sigma_tr, 0.0)
    q0 = omega * first_scattering(rho, h, sun_depth, kappa)
    d = np.asarray(direction, dtype=np.float64)

    rhs, diagonal = q0.copy(), loss.copy()
    faces = []  # per axis, the conductance of the face between points i and i + 1 along it
    for axis in range(3):
        lo, hi = _halves(axis)
        face_d = 2.0 * diffusivity[lo] * diffusivity[hi] / (diffusivity[lo] + diffusivity[hi])
        faces.append(face_d / h**2)
        diagonal[lo] += faces[-1]
        diagonal[hi] += faces[-1]
        # the first moment's flux 3 D Q1 . e_axis through the face, into the cell after it
        flux = 3.0 * face_d * g * 0.5 * (q0[lo] + q0[hi]) * d[axis] / h
        rhs[lo] -= flux
        rhs[hi] += flux
        for end in (0, -1):  # the outer faces, half a spacing beyond the outer points: Marshak's J = phi / 2
            edge = [slice(None)] * 3
            edge[axis] = end
            diagonal[tuple(edge)] += 1.0 / (h * (h / (2.0 * diffusivity[tuple(edge)]) + 2.0))

    def apply(x):
        y = diagonal * x
        for axis, conductance in enumerate(faces):
            lo, hi = _halves(axis)
            y[lo] -= conductance * x[hi]
            y[hi] -= conductance * x[lo]
        return y

    return np.maximum(_conjugate_gradients(apply, rhs, diagonal), 0.0)


def _outside(rho):
    """How far a point is outside the cloud, ``m = 1 - rho / EDGE`` held in [0, 1] (module docstring)."""
    return np.clip(1.0 - rho / EDGE, 0.0, 1.0)


def _diffusivity(sigma_tr, outside, spacing, radius):
    """The diffusion coefficient ``1 / (3 sigma_tr)``, sigma_tr held within ``m BOUNDARY / D`` and ``CELL_DEPTH / h``.

    ``outside`` is m (:func:`_outside`); inside the cloud (m = 0) sigma_tr is held at
    ``1e-3 BOUNDARY / D`` at least, so that the coefficient stays finite where g omega is 1.
    """
    floor = BOUNDARY / float(radius)
    held = np.maximum(sigma_tr, np.maximum(outside, 1e-3) * floor)
    return 1.0 / (3.0 * np.minimum(held, CELL_DEPTH / float(spacing)))


def fick_flux(fluence, density, spacing, optics, radius):
    """The net flux of the diffused light, Fick's ``J = -D grad phi``, per unit sun irradiance.

    ``fluence`` is :func:`sun_fluence`'s on the grid of ``density`` (spacing
    and radius as there), and D its diffusion coefficient. J is held to
    ``|J| <= phi / 3``, where the P1 radiance ``(phi + 3 J . omega) / (4 pi)``
    is nowhere negative (docs/method.md, 'Multiple scattering').

    Returns
    -------
    numpy.ndarray
        (Px, Py, Pz, 3) float64.
    """
    phi = np.asarray(fluence, dtype=np.float64)
    h = float(spacing)
    rho = np.maximum(np.asarray(density, dtype=np.float64), 0.0)
    sigma_tr = float(optics.kappa) * rho * (1.0 - mean_cosine(optics) * float(optics.albedo))
    grad = [np.gradient(phi, h, axis=k) if n > 1 else np.zeros(phi.shape) for k, n in enumerate(phi.shape)]
    flux = -_diffusivity(sigma_tr, _outside(rho), h, radius)[..., None] * np.stack(grad, axis=-1)
    size = np.sqrt(np.sum(flux * flux, axis=-1))
    bound = phi / 3.0
    scale = np.where(size > bound, bound / np.maximum(size, 1e-300), 1.0)
    return flux * scale[..., None]


def _conjugate_gradients(apply, rhs, diagonal):
    """Solve ``A x = rhs`` (A symmetric positive definite, ``apply(x) = A x``) with a Jacobi preconditioner.

    Plain NumPy on the grid's arrays, no BLAS: the vectors are small
    (a grid of about a point per D) and a threaded BLAS only contends with
    the renderer's threads. Measured against ``scipy.sparse.linalg.cg``
    with the same operator and preconditioner as ``LinearOperator``s (the
    paper scene's 42 x 42 x 7 grid, 2 cores, scipy 1.17): 6.5-7.9 ms here,
    17-550 ms there, and its fluence differs in the last bits (4e-16
    relative), which would change the frames' bytes. Stops at the relative residual :data:`TOLERANCE`,
    or after :data:`MAX_ITERATIONS` with a warning (the fluence is then approximate).
    """
    x = np.zeros_like(rhs)
    r = rhs.copy()
    stop = TOLERANCE * np.sqrt(np.sum(rhs * rhs))
    z = r / diagonal
    p = z.copy()
    rz = np.sum(r * z)
    for _ in range(MAX_ITERATIONS):
        if np.sqrt(np.sum(r * r)) <= stop:
            return x
        ap = apply(p)
        alpha = rz / np.sum(p * ap)
        x += alpha * p
        r -= alpha * ap
        z = r / diagonal
        rz, rz_old = np.sum(r * z), rz
        p = z + (rz / rz_old) * p
    if np.sqrt(np.sum(r * r)) > stop:
        warnings.warn(f"the diffusion solve stopped after {MAX_ITERATIONS} iterations at the relative residual "
                      f"{np.sqrt(np.sum(r * r)) / max(np.sqrt(np.sum(rhs * rhs)), 1e-300):.1e} "
                      f"(asked {TOLERANCE:g}): its light is approximate", RuntimeWarning, stacklevel=3)
    return x


def first_scattering(density, spacing, sun_depth, kappa):
    """The sunlight scattered or absorbed per unit volume in each cell, per unit sun irradiance.

    The beam's loss across a cell of size ``spacing`` about each point,
    ``(exp(-kappa tau_in) - exp(-kappa tau_out)) / spacing`` with
    ``tau_in, tau_out = tau -+ rho spacing / 2`` (tau_in at least 0), rather
    than ``kappa rho exp(-kappa tau)`` at the point: the two agree where a cell
    is optically thin, and where it is thick (the top of a dense cloud) the
    cell takes no more than the light that enters it.

    Returns
    -------
    numpy.ndarray
        float64, the shape of ``density``; times the albedo it is ``Q0``.
    """
    tau = np.maximum(np.asarray(sun_depth, dtype=np.float64), 0.0)
    half = 0.5 * np.asarray(density, dtype=np.float64) * spacing
    entry = np.maximum(tau - half, 0.0)
    across = tau + half - entry
    return np.exp(-kappa * entry) * -np.expm1(-kappa * across) / spacing


def _halves(axis):
    """Index tuples of the points before and after each face normal to ``axis``."""
    lo, hi = [slice(None)] * 3, [slice(None)] * 3
    lo[axis], hi[axis] = slice(0, -1), slice(1, None)
    return tuple(lo), tuple(hi)
