"""Closed-form integrals of one metaball's field along a straight line (q = 1).

The one implementation every renderer calls; the formulas, C(s) and P(s, t), are in
docs/method.md, 'Chord integrals'. The partial integral uses its polynomials on [0, 1] only
(beyond the middle, the whole chord minus the mirrored remainder), where they do not cancel,
so the exit point gives exactly :func:`~cavis.metaball.chord_integral`.
"""

from __future__ import annotations

import numpy as np

from ._validate import as_real_array, check_radius
from .wyvill import rim_fraction


def _p2(v):
    """int_0^v x^2 (2 - x)^2 dx for v in [0, 1]."""
    return v**3 * (4.0 / 3.0 - v + v * v / 5.0)


def _p3(v):
    """int_0^v x^3 (2 - x)^3 dx for v in [0, 1]."""
    return v**4 * (2.0 + v * (-12.0 / 5.0 + v * (1.0 - v / 7.0)))


def chord_integral(s, radius):
    """Integral of f along a whole line at distance ``s`` from the center.

    Parameters
    ----------
    s : array_like
        Distance of the line from the metaball's center (world units; sign
        ignored).
    radius : float
        Effective radius D > 0 (world units).

    Returns
    -------
    numpy.ndarray of float64
        C(s) of docs/method.md, 'Chord integrals', shaped like ``s`` (0 for
        ``s >= D``); times q, the billboard texture of eq. 8.

    Raises
    ------
    CavisError
        If ``radius`` is not a finite number > 0 or ``s`` is not numeric.

    Examples
    --------
    >>> round(float(chord_integral(0.0, 1.0)), 6)  # 16/27 + 128/315
    0.998942
    """
    radius = check_radius(radius)
    return _full(rim_fraction(as_real_array(s, "s"), radius), radius)


def _full(w, radius):
    """The whole chord's integral from w = (D^2 - s^2) / D^2."""
    return radius * w * w * np.sqrt(w) * (16.0 / 27.0 + (128.0 / 315.0) * w)


def partial_chord_integral(s, t, radius):
    """Integral of f along a line from its entry into the ball up to position ``t``.

    Parameters
    ----------
    s : array_like
        Distance of the line from the metaball's center (world units; sign
        ignored).
    t : array_like
        Signed position along the line, 0 at the point nearest the center,
        increasing in the direction of travel (world units). Broadcasts
        against ``s``.
    radius : float
        Effective radius D > 0 (world units).

    Returns
    -------
    numpy.ndarray of float64
        0 for ``t`` before the entry point ``-sqrt(D^2 - s^2)``, the full
        :func:`~cavis.metaball.chord_integral` after the exit point, and in between the
        integral of f from the entry point to ``t`` (its derivative in ``t``
        is the field itself).

    Raises
    ------
    CavisError
        If ``radius`` is not a finite number > 0 or ``s``, ``t`` are not numeric.

    Examples
    --------
    >>> bool(np.isclose(partial_chord_integral(0.5, 0.0, 1.0),
    ...                 chord_integral(0.5, 1.0) / 2))
    True
    """
    radius = check_radius(radius)
    w = rim_fraction(as_real_array(s, "s"), radius)
    t = as_real_array(t, "t")
    half = radius * np.sqrt(w)  # L, half the chord length
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(half > 0, 1.0 + t / np.where(half > 0, half, 1.0), 0.0)
    v = np.clip(v, 0.0, 2.0)
    tail = v > 1.0
    m = np.where(tail, 2.0 - v, v)  # mirrored into [0, 1]
    head = radius * w * w * np.sqrt(w) * (5.0 * _p2(m) + 4.0 * w * _p3(m)) / 9.0
    return np.where(tail, _full(w, radius) - head, head)
