"""The sun: its direction and the color of its light at the ground.

:func:`sun_direction` points *towards* the sun, sunlight travels along :func:`light_direction`;
the color is a black body at :data:`SUN_TEMPERATURE` kelvin seen through the air mass of the
sun's elevation, white for a zenith sun (docs/method.md, 'The sun', with the formulas).
"""

from __future__ import annotations

import functools

import numpy as np

from ._color import colour_science

SUN_TEMPERATURE = 5800.0
"""Color temperature of the sun's black body, kelvin."""

AEROSOL_BETA = 0.05
"""Angstrom turbidity: aerosol optical depth at 1 micrometer (clear air)."""

AEROSOL_ALPHA = 1.3
"""Angstrom exponent of the aerosol optical depth."""


def sun_direction(elevation, azimuth):
    """Unit vector from the scene towards the sun.

    Parameters
    ----------
    elevation, azimuth : float
        Degrees; azimuth 0 along +x, 90 along +y.

    Returns
    -------
    numpy.ndarray
        Shape (3,), float64.

    Examples
    --------
    >>> sun_direction(90.0, 0.0).round(12).tolist()
    [0.0, 0.0, 1.0]
    """
    el, az = np.radians(elevation), np.radians(azimuth)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def light_direction(sun):
    """Direction of travel of the sunlight (unit, away from the sun) of a :class:`cavis.scene.Sun`."""
    return -sun_direction(sun.elevation, sun.azimuth)


def air_mass(elevation):
    """Relative optical air mass at ``elevation`` degrees (Kasten and Young 1989).

    1 at the zenith, about 38 at the horizon. Elevations below 0 are treated as 0 (the sun's
    light then grazes the horizon).
    """
    h = max(float(elevation), 0.0)
    return 1.0 / (np.sin(np.radians(h)) + 0.50572 * (h + 6.07995) ** -1.6364)


def _transmitted_rgb(elevation):
    colour = colour_science()  # ~0.5 s to import: only when needed

    shape = colour.SpectralShape(360, 780, 5)
    body = colour.sd_blackbody(SUN_TEMPERATURE, shape)
    lam = shape.wavelengths / 1000.0  # micrometers
    tau_rayleigh = 0.008569 * lam**-4 * (1.0 + 0.0113 * lam**-2 + 0.00013 * lam**-4)
    tau_aerosol = AEROSOL_BETA * lam**-AEROSOL_ALPHA
    trans = np.exp(-air_mass(elevation) * (tau_rayleigh + tau_aerosol))
    sd = colour.SpectralDistribution(body.values * trans, shape.wavelengths, name="sun")
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    xyz = colour.sd_to_XYZ(sd, cmfs=cmfs, method="Integration") / 100.0
    return np.asarray(colour.XYZ_to_sRGB(xyz, apply_cctf_encoding=False), dtype=np.float64)


@functools.lru_cache(maxsize=256)
def sun_color(elevation):
    """Linear sRGB color of direct sunlight at ``elevation`` degrees.

    Normalized so the zenith sun is exactly (1, 1, 1); lower suns are redder
    and dimmer (air mass). Channels are clamped at 0 (sRGB cannot show the
    most saturated reds of a setting sun).

    Returns
    -------
    numpy.ndarray
        Shape (3,), float64, read-only (cached).
    """
    rgb = np.maximum(_transmitted_rgb(elevation) / _transmitted_rgb(90.0), 0.0)
    rgb.setflags(write=False)
    return rgb


def sun_irradiance(sun):
    """The light of a :class:`cavis.scene.Sun`: ``color`` (or :func:`sun_color`) times ``intensity``.

    Returns
    -------
    numpy.ndarray
        Shape (3,), float64, linear RGB.
    """
    color = sun_color(sun.elevation) if sun.color is None else np.asarray(sun.color, dtype=np.float64)
    return color * float(sun.intensity)
