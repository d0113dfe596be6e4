"""Billboard textures R, A (eqs. 8, 9) and the quantization of center densities.

Both, with the quantization rule for ``levels`` textures, are stated in docs/method.md, 'The
billboards'. Since R is linear in q, ``levels=None`` gives the unit (q = 1) texture, from
which a renderer builds ``R = q R1`` and ``A = exp(-kappa q R1)`` exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import CavisError
from ._validate import as_real_array, check_radius
from .chord import chord_integral


def _check_count(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise CavisError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def quantize_q(q, levels=32):
    """Quantize center densities to ``levels`` textures (docs/method.md, 'The billboards').

    Parameters
    ----------
    q : array_like
        Center densities in [0, 1].
    levels : int
        Number of levels L >= 1 (the paper's 32).

    Returns
    -------
    level : numpy.ndarray of int64
        ``min(floor(q L), L - 1)``, in 0 .. L-1, shaped like ``q``.
    q_level : numpy.ndarray of float64
        ``(level + 1/2) / L``, the q the level's texture is drawn for;
        ``|q_level - q| <= 1 / (2 L)``.

    Raises
    ------
    CavisError
        If ``levels`` is not an integer >= 1 or some q is outside [0, 1] or NaN.

    Examples
    --------
    >>> quantize_q([0.01, 0.5, 1.0], 4)
    (array([0, 2, 3]), array([0.125, 0.625, 0.875]))
    """
    levels = _check_count(levels, "levels")
    q = as_real_array(q, "q")
    if not np.all((q >= 0) & (q <= 1)):
        raise CavisError("q must lie in [0, 1] to be quantized")
    level = np.minimum(np.floor(q * levels), levels - 1).astype(np.int64)
    return level, (level + 0.5) / levels


def texel_distances(size, radius):
    """Distance s from the center of each texel's center on a square of side 2D.

    Parameters
    ----------
    size : int
        Texels per side.
    radius : float
        D, world units.

    Returns
    -------
    numpy.ndarray of float64, shape (size, size)
        Texel [row, col] has center ``(-D + (col + 1/2) 2D/size, -D + (row + 1/2) 2D/size)``.
    """
    # (2 i + 1 - size) D / size: exactly antisymmetric, so the texture is exactly symmetric
    centers = (2.0 * np.arange(size) + 1.0 - size) * (radius / size)
    return np.hypot(centers[:, None], centers[None, :])


def billboard_texture(size, radius, kappa, levels=32):
    """Color texture R and transmittance A of a metaball's billboard.

    Parameters
    ----------
    size : int
        Texels per side (>= 1) of the square of side 2D.
    radius : float
        Effective radius D in world units.
    kappa : float
        Extinction coefficient of cloud particles (>= 0, per unit density
        and length).
    levels : int or None
        Number of quantized center densities (see :func:`quantize_q`); None
        for the single unit (q = 1) texture.

    Returns
    -------
    R, A : numpy.ndarray of float64
        Shape (levels, size, size) with ``R[l] = q_l * chord_integral(s, D)``
        for ``q_l = (l + 1/2) / levels``, or (size, size) for the unit
        texture; ``A = exp(-kappa R)`` in (0, 1] (it underflows to 0 only
        where ``kappa R`` exceeds about 745).

    Raises
    ------
    CavisError
        On a size or levels that is not an integer >= 1, a bad radius, or a
        negative or non-finite kappa.

    Examples
    --------
    >>> R, A = billboard_texture(8, 2.0, 1.0, levels=None)
    >>> R.shape, bool(A.min() > 0)
    ((8, 8), True)
    """
    size = _check_count(size, "size")
    radius = check_radius(radius)
    try:
        kappa = float(kappa)
    except (TypeError, ValueError):
        raise CavisError(f"kappa must be a number, got {kappa!r}") from None
    if not (math.isfinite(kappa) and kappa >= 0):
        raise CavisError(f"kappa must be a finite number >= 0, got {kappa!r}")
    unit = chord_integral(texel_distances(size, radius), radius)
    if levels is None:
        R = unit
    else:
        levels = _check_count(levels, "levels")
        q_level = (np.arange(levels) + 0.5) / levels
        R = q_level[:, None, None] * unit
    return R, np.exp(-kappa * R)
