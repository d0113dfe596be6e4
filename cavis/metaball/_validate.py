"""Argument checks shared by the metaball modules: one-line :class:`~cavis.errors.CavisError` on bad input."""

from __future__ import annotations

import math

import numpy as np

from ..errors import CavisError


def check_radius(radius, name="radius"):
    """Return ``radius`` as a float, or raise if it is not a finite number > 0.

    Parameters
    ----------
    radius : float
        The effective radius D (or any other length that must be positive).
    name : str
        Name used in the error message.

    Returns
    -------
    float
    """
    try:
        value = float(radius)
    except (TypeError, ValueError):
        raise CavisError(f"{name} must be a number, got {radius!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise CavisError(f"{name} must be a finite number > 0, got {radius!r}")
    return value


def as_real_array(values, name):
    """Return ``values`` as a float64 array, or raise if it is not real numeric data.

    Parameters
    ----------
    values : array_like
        Numbers (bool, integer or floating point).
    name : str
        Name used in the error message.

    Returns
    -------
    numpy.ndarray of float64
    """
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError):
        raise CavisError(f"{name} must be an array of numbers") from None
    if arr.dtype.kind not in "biuf":
        raise CavisError(f"{name} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)
