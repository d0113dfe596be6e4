"""A physical daylight sky: the model of Preetham, Shirley and Smits (1999).

A. J. Preetham, P. Shirley, B. Smits, "A Practical Analytic Model for
Daylight", SIGGRAPH 1999, section 3 and appendix A.2. The sky's luminance
and its CIE chromaticities x, y along a view direction follow the Perez et
al. (1993) all-weather distribution

    F(theta, gamma) = (1 + A exp(B / cos theta)) (1 + C exp(D gamma) + E cos^2 gamma)

(``theta``: the view direction's angle from the zenith, ``gamma``: its angle
to the sun), as a ratio to the zenith: ``Y = Y_z F(theta, gamma) / F(0, theta_s)``
and likewise for x and y, with ``theta_s`` the sun's zenith angle. The
coefficients A ... E depend linearly on the turbidity T (appendix A.2,
:func:`perez_coefficients`); the zenith luminance is

    Y_z = (4.0453 T - 4.9710) tan chi - 0.2155 T + 2.4192   [kcd m^-2],
    chi = (4/9 - T/120) (pi - 2 theta_s),

and the zenith chromaticities are cubics in ``theta_s`` and quadratics in
T (:func:`zenith_chromaticity`). cavis accepts T in [:data:`MIN_TURBIDITY`,
:data:`MAX_TURBIDITY`]: 2 is a very clear sky, 3 a clear one, 6 a hazy one.
Like every fit of this model its horizon is bright at low turbidity (at T =
2 about 6 times the zenith's luminance opposite a high sun), a known
weakness that Hosek and Wilkie (2012) remedy.

Yxy goes to CIE XYZ (``X = x Y / y``, ``Z = (1 - x - y) Y / y``) and to
linear sRGB by the IEC 61966-2-1 matrix (:data:`XYZ_TO_SRGB`).

Units: one exposure for the sun and the sky
-------------------------------------------
The renderers' light is the sun's irradiance ``intensity * sun_color(h)``
(:mod:`cavis.render.sun`), with ``sun_color(90) = (1, 1, 1)``: ``intensity``
is, in the renderers' unit, the direct normal illuminance of the *zenith*
sun, whose physical value is ``E_n = E_0 T_v``: the luminous solar constant
``E_0`` = 133.8 klx (:data:`SOLAR_ILLUMINANCE`; Darula, Kittler and Gueymard
2005, "Reference luminous solar constant and solar luminance for illuminance
calculations", Solar Energy 79) times the luminous transmittance ``T_v`` of
one air mass of the atmosphere of :mod:`cavis.render.sun` (its Rayleigh and
aerosol optical depths weighted by its 5800 K black body and the CIE 1931
``y`` function: 0.816, so ``E_n`` = 109 klx, the clear-sky direct normal
illuminance measured at a high sun). A sun at elevation ``h`` is dimmer by
``sun_color(h)``, from the same atmosphere, so the ratio of the sky's
radiance to the sun's irradiance is the physical one at every elevation when
the sky's luminance in cd m^-2 is multiplied by ``intensity / E_n``
(:func:`luminance_scale`): a sky radiance of 1 is a luminance of ``E_n /
intensity`` cd m^-2.

Color: :func:`~cavis.render.sun.sun_color` divides the sun's sRGB channel by
channel by that of the zenith sun, so the picture is white-balanced to the
zenith sun. The sky's sRGB is divided by the same white (the zenith sun's
sRGB at luminance 1, of ``_zenith_sun``), so sky and sun are balanced alike.

Note: the sun's atmosphere has the Angstrom turbidity 0.05 of
:data:`~cavis.render.sun.AEROSOL_BETA`, which is Preetham's T ~ 2.1 by his
``beta = 0.04608 T - 0.04586``; the sky's ``turbidity`` does not change the
sun.

Directions below the horizon see the sky at the horizon along the same
azimuth (as the gradient background does); a sun below the horizon is taken
at the horizon.
"""

from __future__ import annotations

import functools

import numpy as np

from ..scene import TURBIDITY_RANGE
from . import sun
from ._color import colour_science
from .sun import sun_direction

__all__ = [
    "MIN_TURBIDITY", "MAX_TURBIDITY", "SOLAR_ILLUMINANCE", "XYZ_TO_SRGB", "perez_coefficients", "perez",
    "zenith_luminance", "zenith_chromaticity", "sky_xyY", "luminance_scale", "sky_radiance",
]

MIN_TURBIDITY = TURBIDITY_RANGE[0]
"""Smallest turbidity accepted: below it the fit's zenith term ``1 + A exp(B)`` nears 0
(0.03 at T = 1.7), so the horizon comes out tens of times the zenith."""

MAX_TURBIDITY = TURBIDITY_RANGE[1]
"""Largest turbidity accepted (the fit's range)."""

SOLAR_ILLUMINANCE = 133_800.0
"""Luminous solar constant E_0, lux (Darula, Kittler and Gueymard 2005)."""

XYZ_TO_SRGB = np.array([
    [3.2406, -1.5372, -0.4986],
    [-0.9689, 1.8758, 0.0415],
    [0.0557, -0.2040, 1.0570],
])
"""CIE XYZ -> linear sRGB (IEC 61966-2-1:1999, D65)."""

# Preetham et al. 1999, appendix A.2: rows A, B, C, D, E; columns (per T, constant)
_PEREZ = {
    "Y": np.array([[0.1787, -1.4630], [-0.3554, 0.4275], [-0.0227, 5.3251], [0.1206, -2.5771], [-0.0670, 0.3703]]),
    "x": np.array([[-0.0193, -0.2592], [-0.0665, 0.0008], [-0.0004, 0.2125], [-0.0641, -0.8989], [-0.0033, 0.0452]]),
    "y": np.array([[-0.0167, -0.2608], [-0.0950, 0.0092], [-0.0079, 0.2102], [-0.0441, -1.6537], [-0.0109, 0.0529]]),
}

# zenith chromaticity: [T^2, T, 1] @ M @ [theta_s^3, theta_s^2, theta_s, 1]
_ZENITH_X = np.array([
    [0.00166, -0.00375, 0.00209, 0.0],
    [-0.02903, 0.06377, -0.03202, 0.00394],
    [0.11693, -0.21196, 0.06052, 0.25886],
])
_ZENITH_Y = np.array([
    [0.00275, -0.00610, 0.00317, 0.0],
    [-0.04214, 0.08970, -0.04153, 0.00516],
    [0.15346, -0.26756, 0.06670, 0.26688],
])

_COS_FLOOR = 1e-4  # cos(theta) at the horizon: B / cos(theta) -> -1e4 B, exp underflows to 0 for B < 0


def perez_coefficients(turbidity):
    """The Perez coefficients A ... E of Y, x and y at ``turbidity``: dict name -> array (5,)."""
    t = float(turbidity)
    return {name: m[:, 0] * t + m[:, 1] for name, m in _PEREZ.items()}


def perez(theta, gamma, coefficients):
    """The Perez distribution F(theta, gamma) for coefficients (A, B, C, D, E); angles in radians, broadcast."""
    a, b, c, d, e = coefficients
    cos_theta = np.maximum(np.cos(theta), _COS_FLOOR)
    return (1.0 + a * np.exp(b / cos_theta)) * (1.0 + c * np.exp(d * gamma) + e * np.cos(gamma) ** 2)


def zenith_luminance(turbidity, theta_s):
    """The zenith's luminance, kcd m^-2, for the sun at zenith angle ``theta_s`` (radians, at most pi/2)."""
    t = float(turbidity)
    chi = (4.0 / 9.0 - t / 120.0) * (np.pi - 2.0 * theta_s)
    return (4.0453 * t - 4.9710) * np.tan(chi) - 0.2155 * t + 2.4192


def zenith_chromaticity(turbidity, theta_s):
    """The zenith's CIE 1931 chromaticity (x, y) for the sun at zenith angle ``theta_s`` (radians)."""
    t = float(turbidity)
    tv = np.array([t * t, t, 1.0])
    sv = np.array([theta_s**3, theta_s**2, theta_s, 1.0])
    return float(tv @ _ZENITH_X @ sv), float(tv @ _ZENITH_Y @ sv)


def sky_xyY(directions, elevation, azimuth, turbidity):
    """The sky's chromaticity and luminance along unit ``directions`` (..., 3).

    Parameters
    ----------
    directions : array_like
        Unit view directions (z up), shape (..., 3); below the horizon, the horizon along the same azimuth.
    elevation, azimuth : float
        The sun, degrees (:func:`~cavis.render.sun.sun_direction`); below 0 taken as 0.
    turbidity : float

    Returns
    -------
    x, y, Y : numpy.ndarray
        Shape (...), float64; Y in cd m^-2.
    """
    d = np.asarray(directions, dtype=np.float64)
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-300)
    below = d[..., 2] < 0.0
    if np.any(below):
        flat = d.copy()
        flat[..., 2] = 0.0
        norm = np.linalg.norm(flat, axis=-1, keepdims=True)
        straight_down = norm[..., 0] < 1e-12
        flat[straight_down] = (1.0, 0.0, 0.0)
        flat = flat / np.where(straight_down[..., None], 1.0, norm)
        d = np.where(below[..., None], flat, d)
    theta_s = np.radians(90.0 - min(max(float(elevation), 0.0), 90.0))  # the sun's zenith angle
    s = sun_direction(90.0 - np.degrees(theta_s), azimuth)
    theta = np.arccos(np.clip(d[..., 2], -1.0, 1.0))
    gamma = np.arccos(np.clip(d @ s, -1.0, 1.0))
    coeffs = perez_coefficients(turbidity)
    out = []
    zx, zy = zenith_chromaticity(turbidity, theta_s)
    zY = 1000.0 * zenith_luminance(turbidity, theta_s)
    for name, zenith in (("x", zx), ("y", zy), ("Y", zY)):
        out.append(zenith * perez(theta, gamma, coeffs[name]) / perez(0.0, theta_s, coeffs[name]))
    return tuple(out)


def _xyY_to_srgb(x, y, Y):
    y = np.maximum(y, 1e-9)
    xyz = np.stack([x * Y / y, Y, (1.0 - x - y) * Y / y], axis=-1)
    return xyz @ XYZ_TO_SRGB.T


@functools.lru_cache(maxsize=1)
def _zenith_sun():
    """(luminous transmittance T_v of one air mass, the zenith sun's sRGB at luminance 1) of :mod:`cavis.render.sun`."""
    colour = colour_science()
    shape = colour.SpectralShape(360, 780, 5)
    body = colour.sd_blackbody(sun.SUN_TEMPERATURE, shape)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    y_body = float(colour.sd_to_XYZ(body, cmfs=cmfs, method="Integration")[1]) / 100.0
    rgb = sun._transmitted_rgb(90.0)  # the same spectrum sun_color normalizes by
    y_sun = float(np.asarray(colour.sRGB_to_XYZ(rgb, apply_cctf_decoding=False))[1])
    white = rgb / y_sun
    white.setflags(write=False)
    return y_sun / y_body, white


def luminance_scale(intensity):
    """Renderer radiance per cd m^-2 for a sun of ``intensity``: ``intensity / (E_0 T_v)`` (module docstring)."""
    return float(intensity) / (SOLAR_ILLUMINANCE * _zenith_sun()[0])


def sky_radiance(directions, elevation, azimuth, turbidity=3.0, intensity=1.0):
    """Linear sRGB radiance of the sky along unit ``directions`` (..., 3), in the renderers' unit.

    The unit is that of a sun of ``intensity`` (the scene's ``sun.intensity``):
    see the module docstring. Finite everywhere, at least 0.

    Returns
    -------
    numpy.ndarray
        Shape (..., 3), float64.
    """
    x, y, Y = sky_xyY(directions, elevation, azimuth, turbidity)
    rgb = _xyY_to_srgb(x, y, Y) / _zenith_sun()[1] * luminance_scale(intensity)
    return np.maximum(np.nan_to_num(rgb, nan=0.0, posinf=0.0, neginf=0.0), 0.0)
