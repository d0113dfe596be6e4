"""Wyvill's soft-object field function f(r, D), the shape of one metaball.

f is computed in its factored form ``u^2 (5 + 4 u) / 9`` with ``u = (D - r)(D + r) / D^2``, which
keeps full relative accuracy near the rim (docs/method.md, 'The continuous density').
"""

from __future__ import annotations

import math

import numpy as np

from ._validate import as_real_array, check_radius

#: Integral of ``f(|x|, D)`` over all space, divided by D^3: 4 pi * 184/2835 (= 736 pi / 2835).
VOLUME_INTEGRAL_COEFF = 4.0 * math.pi * 184.0 / 2835.0


def rim_fraction(r, radius):
    """Return u = (D^2 - r^2) / D^2 clamped at 0, computed as (D - r)(D + r) / D^2.

    Parameters
    ----------
    r : array_like
        Distances (their sign is ignored).
    radius : float
        Effective radius D > 0 (already validated).

    Returns
    -------
    numpy.ndarray of float64
        u in [0, 1]; 0 at and beyond the radius (NaN stays NaN).
    """
    r = np.minimum(np.abs(r), radius)  # also keeps huge r from overflowing
    return (radius - r) * (radius + r) / (radius * radius)


def field(r, radius):
    """Wyvill's field function f(r, D), vectorised.

    Parameters
    ----------
    r : array_like
        Distances from the metaball's center (world units; sign ignored).
    radius : float
        Effective radius D > 0 (world units).

    Returns
    -------
    numpy.ndarray of float64
        f in [0, 1], shaped like ``r``: 1 at the center, 1/2 at D/2, exactly
        0 at and beyond D, with a continuous first derivative there.

    Raises
    ------
    CavisError
        If ``radius`` is not a finite number > 0 or ``r`` is not numeric.

    Examples
    --------
    >>> float(field(1.0, 2.0))
    0.5
    """
    radius = check_radius(radius)
    u = rim_fraction(as_real_array(r, "r"), radius)
    return u * u * (5.0 + 4.0 * u) / 9.0


def field_integral(radius):
    """Integral of one metaball's field (q = 1) over all space: 736 pi / 2835 D^3.

    Parameters
    ----------
    radius : float
        Effective radius D > 0.

    Returns
    -------
    float
    """
    radius = check_radius(radius)
    return VOLUME_INTEGRAL_COEFF * radius**3
