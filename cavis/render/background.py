"""What the eye sees where no cloud is: a constant color or a sky gradient.

The gradient depends only on the view ray's direction: with
``e = clamp(d_z, 0, 1)`` (the sine of the ray's elevation above the
horizon; rays below the horizon see the horizon color) the radiance is
``horizon + (zenith - horizon) * e``. A billboard renderer and the ray
marcher both evaluate it per pixel ray, so they see the same sky.
"""

from __future__ import annotations

import numpy as np

from ..scene import BACKGROUNDS  # noqa: F401  (the kinds this module draws, read here by its callers)


def background_radiance(background, directions):
    """Linear RGB of the sky seen along unit ``directions`` (..., 3).

    Parameters
    ----------
    background : cavis.scene.Background
    directions : numpy.ndarray
        Unit view-ray directions, shape (..., 3).

    Returns
    -------
    numpy.ndarray
        Shape (..., 3), float64.
    """
    directions = np.asarray(directions, dtype=np.float64)
    if background.kind == "constant":
        return np.broadcast_to(np.asarray(background.color, dtype=np.float64), directions.shape).copy()
    e = np.clip(directions[..., 2:3], 0.0, 1.0)
    horizon = np.asarray(background.horizon, dtype=np.float64)
    zenith = np.asarray(background.zenith, dtype=np.float64)
    return horizon + (zenith - horizon) * e


def background_image(background, camera):
    """The background of every pixel of an :class:`~cavis.render.camera.EyeCamera`, (H, W, 3) float64."""
    _, directions = camera.rays()
    return background_radiance(background, directions)
