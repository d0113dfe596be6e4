"""From linear radiance to 8-bit sRGB pictures.

The renderers return linear RGB (float32, row 0 at the top). For a picture
the radiance is multiplied by ``exposure``, clipped to [0, 1] and encoded
with colour-science's sRGB transfer function (``colour.cctf_encoding``),
rounded to the nearest of 256 codes.

Evaluating the transfer function per pixel costs more than rendering a frame,
so :func:`to_srgb8` uses its inverse once instead: the linear value at which
the code changes from k to k + 1 is ``cctf_decoding((k + 0.5) / 255)``. A
table over ``2**16`` equal cells of [0, 1] holds the code at each cell's
start and the one threshold that can fall inside the cell (the thresholds
are at least 3e-4 apart, the cells 1.5e-5 wide), so a pixel's code is one
table look-up and one comparison: the same code as encoding directly, except
for values within rounding of a threshold.
"""

from __future__ import annotations

import functools

import numpy as np

from ..atomic import atomic_path
from ._color import colour_science
from ..errors import CavisError

__all__ = ["to_srgb8", "write_png"]

_CELLS = 1 << 16


@functools.lru_cache(maxsize=1)
def _srgb_table():
    """(code at each cell start, threshold inside each cell or +inf), see the module."""
    colour = colour_science()

    thresholds = np.asarray(colour.cctf_decoding((np.arange(255) + 0.5) / 255.0, function="sRGB"))
    starts = np.arange(_CELLS, dtype=np.float64) / _CELLS
    base = np.searchsorted(thresholds, starts, side="right").astype(np.uint8)
    inside = np.full(_CELLS, np.inf, dtype=np.float64)
    cell = np.floor(thresholds * _CELLS).astype(np.int64)
    exact = thresholds * _CELLS != cell  # a threshold on a cell start is already in base
    inside[cell[exact]] = thresholds[exact]
    return base, inside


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
    linear = np.asarray(linear)
    if linear.ndim != 3 or linear.shape[2] != 3:
        raise CavisError(f"image: expected an (H, W, 3) array, got shape {linear.shape}")
    if not (np.isfinite(exposure) and exposure > 0):
        raise CavisError(f"image: exposure must be a finite number > 0, got {exposure!r}")
    scaled = np.nan_to_num(linear * np.float64(exposure), nan=0.0, posinf=1.0, neginf=0.0)
    np.clip(scaled, 0.0, 1.0, out=scaled)
    base, inside = _srgb_table()
    cell = np.minimum((scaled * _CELLS).astype(np.intp), _CELLS - 1)
    code = base[cell]
    code += scaled >= inside[cell]
    return code


def _png_color_chunks(text=None):
    """``PngInfo`` with the chunks that say the pixels are sRGB (and ``text``: key -> value, as tEXt chunks).

    ``sRGB`` (rendering intent 0, perceptual), and the ``gAMA`` and ``cHRM``
    values the PNG specification (section 11.3.3.5) asks writers of sRGB to
    add for decoders that do not know the sRGB chunk.
    """
    import struct

    from PIL.PngImagePlugin import PngInfo

    info = PngInfo()
    info.add(b"sRGB", b"\x00")
    info.add(b"gAMA", struct.pack(">I", 45455))
    white_and_primaries = (31270, 32900, 64000, 33000, 30000, 60000, 15000, 6000)
    info.add(b"cHRM", struct.pack(">8I", *white_and_primaries))
    for key, value in (text or {}).items():
        info.add_text(key, value)
    return info


def write_png(path, linear, exposure=1.0, text=None):
    """Write a linear RGB image as an sRGB PNG (with its sRGB chunk), atomically (temporary name, then rename).

    Parameters
    ----------
    path : str or os.PathLike
    linear : array_like
        Shape (H, W, 3), linear RGB, row 0 at the top.
    exposure : float
        See :func:`to_srgb8`.
    text : dict of str, optional
        Written as PNG tEXt chunks before the pixels (the frame loop records its scene there).
    """
    import imageio.v3 as iio

    pixels = to_srgb8(linear, exposure)
    # encoded in memory, then written in one call: a full disk is one OSError, and no
    # half-closed image plugin is left to complain when it is collected
    # (zlib level 3: half the time of the default 6 for files ~20 % larger)
    data = iio.imwrite("<bytes>", pixels, extension=".png", compress_level=3, pnginfo=_png_color_chunks(text))
    with atomic_path(path, suffix=".png") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
