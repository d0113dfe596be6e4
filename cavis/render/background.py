"""What the eye sees where no cloud is: a constant color, a sky gradient or a physical sky.

The gradient depends only on the view ray's direction (docs/method.md, 'The sky background');
every renderer evaluates it per pixel ray, so they all see the same sky.

The physical sky (``kind = "sky"``) is the daylight model of Preetham,
Shirley and Smits (1999) driven by the sun's elevation and azimuth and the
background's ``turbidity`` (:mod:`cavis.render.sky`), in the unit of the
sun's ``intensity``, so that one exposure fits the sunlit clouds and the sky.
It depends on the sun: :func:`background_radiance` and
:func:`background_image` take the scene's :class:`~cavis.scene.Sun` for it.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from ..scene import BACKGROUNDS  # noqa: F401  (the kinds this module draws, read here by its callers)
from .sky import sky_radiance

DEFAULT_TURBIDITY = 3.0
"""The sky's turbidity where the background has none (``background.turbidity``'s default)."""


def _sky(background, sun):
    if sun is None:
        raise CavisError('background: kind "sky" depends on the sun: pass the scene\'s sun (scene.sun)')
    return getattr(background, "turbidity", DEFAULT_TURBIDITY)


def background_radiance(background, directions, sun=None):
    """Linear RGB of the sky seen along unit ``directions`` (..., 3).

    Parameters
    ----------
    background : cavis.scene.Background
    directions : numpy.ndarray
        Unit view-ray directions, shape (..., 3).
    sun : cavis.scene.Sun, optional
        The scene's sun: needed (only) by ``kind = "sky"``.

    Returns
    -------
    numpy.ndarray
        Shape (..., 3), float64.
    """
    directions = np.asarray(directions, dtype=np.float64)
    if background.kind == "constant":
        return np.broadcast_to(np.asarray(background.color, dtype=np.float64), directions.shape).copy()
    if background.kind == "sky":
        turbidity = _sky(background, sun)
        return sky_radiance(directions, sun.elevation, sun.azimuth, turbidity, sun.intensity)
    e = np.clip(directions[..., 2:3], 0.0, 1.0)
    horizon = np.asarray(background.horizon, dtype=np.float64)
    zenith = np.asarray(background.zenith, dtype=np.float64)
    return horizon + (zenith - horizon) * e


def background_image(background, camera, sun=None):
    """The background of every pixel of an :class:`~cavis.render.camera.EyeCamera`, (H, W, 3) float64.

    ``sun``: as for :func:`background_radiance`.
    """
    _, directions = camera.rays()
    return background_radiance(background, directions, sun)


def hemisphere_radiance(background, sun=None, nodes=48):
    """The background's radiance integrated over solid angle, above and below the horizon: (up, down), RGB each.

    What the sky lights the clouds with (``sr`` times the radiance unit). A
    constant color ``c`` gives ``2 pi c`` each; a gradient ``pi (horizon +
    zenith)`` above and ``2 pi horizon`` below; the physical sky is
    integrated numerically (Gauss-Legendre in the cosine of the zenith angle,
    ``nodes`` x ``2 nodes`` directions), below the horizon its horizon ring
    (what :func:`background_radiance` shows there) times ``2 pi``.
    """
    if background.kind == "constant":
        c = 2 * np.pi * np.asarray(background.color, dtype=np.float64)
        return c, c.copy()
    if background.kind != "sky":
        horizon = np.asarray(background.horizon, dtype=np.float64)
        return np.pi * (horizon + np.asarray(background.zenith, dtype=np.float64)), 2 * np.pi * horizon
    _sky(background, sun)
    mu, w = np.polynomial.legendre.leggauss(nodes)
    mu, w = 0.5 * (mu + 1.0), 0.5 * w  # [0, 1]
    phi = (np.arange(2 * nodes) + 0.5) * (np.pi / nodes)
    m, f = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1.0 - m * m)
    dirs = np.stack([s * np.cos(f), s * np.sin(f), m], axis=-1)
    up = np.einsum("i,ijc->c", w, background_radiance(background, dirs, sun)) * (2 * np.pi / (2 * nodes))
    ring = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)
    down = 2 * np.pi * background_radiance(background, ring, sun).mean(axis=0)
    return up, down
