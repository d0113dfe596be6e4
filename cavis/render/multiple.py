"""The fast approximation of multiple scattering (``optics.scattering = "multiple"``).

Light scattered more than once is what makes clouds white: on the paper
scene every order together carries about 5.5 times the radiance of the
first (Mitsuba 3, :mod:`cavis.render.mitsuba`). The fast renderers add it
as a second source beside single scattering, from the same sun optical
depth tau they already have, in the octave form of production cloud
renderers (Wrenninge et al., "Oz: the great and volumetric", 2013; Hillaire,
"Physically based sky, atmosphere and cloud rendering in Frostbite", 2016):
the i-th octave sees the sun through ``a^i`` of the extinction, scatters
``b^i`` of the light and has the phase function's asymmetry scaled by
``c``, standing for the light that diffused deeper, lost some energy and
its direction. Per unit of scattering, at a point of sun depth tau,

    W(x) = (1 - exp(-kappa s(x))) * sum_{i=1}^{N} b^i exp(-a^i kappa tau(x))

with ``s`` the cloud's local optical size per unit kappa: the density
averaged over a Gaussian of width :data:`SIZE_RADIUS` D, times that width.
The factor ``1 - exp(-kappa s)`` is the chance that light scattered once
meets the cloud again; it makes the multiple part vanish as (kappa s)^2 where
the cloud is thin (single scattering as kappa s), so that optical thickness
to 0 gives single scattering.
The radiance a sample sends to the eye is then

    omega E_sun (p(theta) exp(-kappa tau) + p_c(theta) W) * (scattered fraction)

with ``p_c`` the scene's phase function with ``g`` scaled by ``c``
(:func:`multiple_phase`).

The sky lights the clouds too: from above with its irradiance over the
upper hemisphere (:func:`sky_irradiance`) through the optical depth toward
the zenith, from below with the lower hemisphere's through the depth toward
the ground, each once and in octaves as the sun, isotropically. Per unit of
the total sky irradiance E_sky that light is F (:func:`sky_weight`), and a
sample scatters ``omega E_sky F / (4 pi)`` of it (:func:`sky_light`).

The parameters :data:`OCTAVES` and :data:`SIZE_RADIUS` were fitted to
Mitsuba's every-order images of the paper, back-lit, solid and low-sun
scenes (80 x 60 and 100 x 75 pixels), minimizing the largest relative RMSE
among the parameters that keep a conservative half-space within its exact
radiance, ``1/2 + sum_i b^i / (1 + a^i) <= H(1)^2 / 2`` (sun and eye
overhead, isotropic phase: the tests). That bound limits the fit: the best
parameters without it (0.13 to 0.23 off Mitsuba) send back 20 % more light
than a half-space can. The fitted ones are 0.19 to 0.28 off Mitsuba where
single scattering is 0.51 to 0.83 off (docs/guide/renderers.md).
"""

from __future__ import annotations

import dataclasses
import weakref

import numpy as np

from .optics import FOUR_PI, scene_phase

#: directions of travel of the sky's light from above and from below
UP, DOWN = np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0])


@dataclasses.dataclass(frozen=True)
class Octaves:
    """The octave sum's parameters.

    Attributes
    ----------
    a : float
        Extinction toward the sun kept per octave, in (0, 1).
    b : float
        Scattered light kept per octave, in (0, 1).
    c : float
        Asymmetry g kept by the multiple part's phase function, in [0, 1].
    n : int
        Octaves summed (after the single scattering), >= 1.
    """

    a: float
    b: float
    c: float
    n: int


#: the fitted parameters (see the module docstring)
OCTAVES = Octaves(a=0.7, b=0.95, c=0.7, n=4)

#: width, in metaball radii D, of the Gaussian over which :func:`optical_size` averages the density
SIZE_RADIUS = 1.0


def multiple_weight(sun_depth, size, kappa, octaves=OCTAVES):
    """W of the module docstring: the multiple part's sun factor per unit of scattering.

    Parameters
    ----------
    sun_depth, size : array_like
        Optical depth to the sun and local optical size, both per unit kappa.
    kappa : float
    octaves : Octaves

    Returns
    -------
    numpy.ndarray
        float64, the broadcast shape of ``sun_depth`` and ``size``.
    """
    tau = kappa * np.maximum(np.asarray(sun_depth, dtype=np.float64), 0.0)
    out = np.zeros(np.broadcast(tau, np.asarray(size)).shape)
    for i in range(1, octaves.n + 1):
        out += octaves.b**i * np.exp(-(octaves.a**i) * tau)
    return out * -np.expm1(-kappa * np.maximum(np.asarray(size, dtype=np.float64), 0.0))


def sky_irradiance(background):
    """The sky's radiance integrated over the upper and the lower hemisphere (RGB each, W m^-2 per unit radiance).

    A gradient sky ``horizon + (zenith - horizon) max(z, 0)`` gives ``pi (horizon + zenith)``
    from above (z is uniform in [0, 1] over a hemisphere) and ``2 pi horizon`` from below.
    """
    if background.kind == "constant":
        c = 2 * np.pi * np.asarray(background.color, dtype=np.float64)
        return c, c.copy()
    horizon = np.asarray(background.horizon, dtype=np.float64)
    return np.pi * (horizon + np.asarray(background.zenith, dtype=np.float64)), 2 * np.pi * horizon


def sky_light(optics, background):
    """``omega E_sky / (4 pi)``: what a sample scatters toward the eye per unit of F (RGB)."""
    return optics.albedo * sum(sky_irradiance(background)) / FOUR_PI


def sky_weight(depth_up, depth_down, size, kappa, background, octaves=OCTAVES):
    """The sky's light reaching points per unit of its total irradiance E_sky, F (module docstring).

    ``depth_up``, ``depth_down``: optical depths per unit kappa toward the
    zenith and toward the ground. The colors of the two hemispheres are
    merged by their luminance, so that one color (their sum) carries both.

    Returns
    -------
    numpy.ndarray
        float64; the light scattered is ``omega E_sky F / (4 pi)`` with E_sky
        the sum of :func:`sky_irradiance`.
    """
    up, down = sky_irradiance(background)
    lum = np.array([0.2126, 0.7152, 0.0722])
    total = float(lum @ (up + down))
    if total <= 0:
        return np.zeros(np.broadcast(np.asarray(depth_up), np.asarray(size)).shape)
    out = 0.0
    for depth, share in ((depth_up, lum @ up / total), (depth_down, lum @ down / total)):
        tau = kappa * np.maximum(np.asarray(depth, dtype=np.float64), 0.0)
        out = out + share * (np.exp(-tau) + multiple_weight(depth, size, kappa, octaves))
    return out


def multiple_optics(optics, octaves=OCTAVES):
    """The optics of the multiple part: the scene's, the phase function's asymmetry g scaled by ``octaves.c``."""
    return dataclasses.replace(optics, g=octaves.c * optics.g)


def multiple_phase(optics, cos_theta, octaves=OCTAVES):
    """The multiple part's phase function p_c at ``cos_theta`` (that of :func:`multiple_optics`)."""
    return scene_phase(multiple_optics(optics, octaves), cos_theta)


_DIFFUSE_FIELDS = weakref.WeakKeyDictionary()


def diffuse_fields(metaballs):
    """The fields of the diffuse light on a grid of 2 points per D: optical size and column depths.

    They vary over a metaball, not a voxel: the grid of
    :func:`cavis.render.lightvolume.density_grid` at 2 points per D (for a
    set on a lattice with D = 2 cells, its lattice points). They depend on
    the metaballs alone, so each set computes them once, whichever renderer
    (billboards or march) and camera draw it.

    Returns
    -------
    size, depth_up, depth_down : numpy.ndarray
        Per unit kappa, on the grid.
    origin : numpy.ndarray
    spacing : float
    """
    from .lightvolume import density_grid, depth_grid

    if metaballs not in _DIFFUSE_FIELDS:
        density, origin, spacing = density_grid(metaballs, 2)
        size = optical_size(density, spacing, float(metaballs.radius))
        up, down = (depth_grid(metaballs, d, 2, density, origin, spacing) for d in (UP, DOWN))
        _DIFFUSE_FIELDS[metaballs] = (size, up, down, origin, spacing)
    return _DIFFUSE_FIELDS[metaballs]


def center_fields(metaballs):
    """:func:`diffuse_fields` at each metaball's center, interpolated trilinearly (for the billboards).

    Returns
    -------
    size, depth_up, depth_down : numpy.ndarray
        (N,) float64 each, per unit kappa.
    """
    from scipy.ndimage import map_coordinates

    if len(metaballs) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    *grids, origin, spacing = diffuse_fields(metaballs)
    where = ((np.asarray(metaballs.centers, dtype=np.float64) - origin) / spacing).T
    return tuple(map_coordinates(np.asarray(g, dtype=np.float64), where, order=1, mode="nearest") for g in grids)


def optical_size(density, spacing, radius):
    """The local optical size per unit kappa, ``s``, on a density grid.

    Parameters
    ----------
    density : numpy.ndarray
        (Px, Py, Pz) rho on a regular grid (outer points 0).
    spacing, radius : float
        The grid's spacing and the metaball radius D (world units).

    Returns
    -------
    numpy.ndarray
        float32, the density averaged over a Gaussian of standard deviation
        ``SIZE_RADIUS * D`` (zero beyond the grid), times that width.
    """
    from scipy.ndimage import gaussian_filter

    width = SIZE_RADIUS * float(radius)
    blurred = gaussian_filter(np.asarray(density, dtype=np.float32), sigma=width / float(spacing),
                              mode="constant", truncate=3.0)
    return (blurred * width).astype(np.float32)


def billboard_multiple(metaballs, light, scene, octaves=OCTAVES):
    """The light beyond single scattering at each metaball: the sun's ``E_sun W`` (N, 3) and the sky's F (N,).

    The sun's transmittance to a metaball is ``E / E_sun`` (grey: kappa is
    the same in every channel), so W follows from it and the metaball's
    :func:`center_fields` without another pass, as does F.
    """
    from .sun import sun_irradiance

    e_sun = sun_irradiance(scene.sun)
    kappa = float(scene.optics.kappa)
    light = np.asarray(light, dtype=np.float64).reshape(-1, 3)
    if kappa <= 0 or len(light) == 0:
        return np.zeros_like(light), np.zeros(len(light))
    size, depth_up, depth_down = center_fields(metaballs)
    sun = np.zeros_like(light)
    if e_sun.max() > 0:
        k = int(np.argmax(e_sun))
        transmittance = np.clip(light[:, k] / e_sun[k], 1e-300, 1.0)
        sun = multiple_weight(-np.log(transmittance) / kappa, size, kappa, octaves)[:, None] * e_sun
    return sun, sky_weight(depth_up, depth_down, size, kappa, scene.background, octaves)
