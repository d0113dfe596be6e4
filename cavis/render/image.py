"""From linear radiance to 8-bit sRGB pictures.

The renderers return linear RGB (float32, row 0 at the top). For a picture
the radiance is multiplied by ``exposure``, clipped to [0, 1] and encoded
with colour-science's sRGB transfer function (``colour.cctf_encoding``).
"""

from __future__ import annotations

import numpy as np

from ..atomic import atomic_path
from ..errors import CavisError


def to_srgb8(linear, exposure=1.0):
    """Encode a linear RGB image as 8-bit sRGB.

    Parameters
    ----------
    linear : array_like
        Shape (H, W, 3), linear RGB; NaN counts as 0.
    exposure : float
        Multiplier (> 0) applied before encoding.

    Returns
    -------
    numpy.ndarray
        Shape (H, W, 3), uint8.

    Raises
    ------
    CavisError
        If the image is not (H, W, 3) or ``exposure`` is not a positive finite number.
    """
    import colour

    linear = np.asarray(linear, dtype=np.float64)
    if linear.ndim != 3 or linear.shape[2] != 3:
        raise CavisError(f"image: expected an (H, W, 3) array, got shape {linear.shape}")
    if not (np.isfinite(exposure) and exposure > 0):
        raise CavisError(f"image: exposure must be a finite number > 0, got {exposure!r}")
    scaled = np.clip(np.nan_to_num(linear * exposure, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    encoded = np.asarray(colour.cctf_encoding(scaled, function="sRGB"))
    return np.round(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


def write_png(path, linear, exposure=1.0):
    """Write a linear RGB image as an sRGB PNG, atomically (temporary name, then rename).

    Parameters
    ----------
    path : str or os.PathLike
    linear : array_like
        Shape (H, W, 3), linear RGB, row 0 at the top.
    exposure : float
        See :func:`to_srgb8`.
    """
    import imageio.v3 as iio

    pixels = to_srgb8(linear, exposure)
    with atomic_path(path, suffix=".png") as tmp:
        iio.imwrite(tmp, pixels, extension=".png")
