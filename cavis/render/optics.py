"""Phase functions: how much of the scattered light goes in each direction.

Each is normalized over the sphere, of the scattering angle theta (0 forward) between the
sunlight's direction of travel and the direction to the eye (docs/method.md, 'The physical
model', with the formulas). Functions take ``cos_theta`` (any array shape) and return float64
values of the same shape.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from ..scene import PHASES

FOUR_PI = 4.0 * np.pi


def isotropic(cos_theta):
    """Isotropic phase function, ``1 / (4 pi)`` in every direction.

    Parameters
    ----------
    cos_theta : array_like
        Cosine of the scattering angle (only its shape is used).

    Returns
    -------
    numpy.ndarray
    """
    return np.full(np.shape(cos_theta), 1.0 / FOUR_PI)


def henyey_greenstein(cos_theta, g):
    """Henyey-Greenstein phase function with asymmetry ``g`` in (-1, 1).

    g > 0 scatters forward, g = 0 is isotropic. The denominator is at least ``(1 - |g|)^2 > 0``.

    Examples
    --------
    >>> float(henyey_greenstein(0.3, 0.0) * 4 * np.pi)
    1.0
    """
    mu = np.clip(np.asarray(cos_theta, dtype=np.float64), -1.0, 1.0)
    base = 1.0 + g * g - 2.0 * g * mu
    return (1.0 - g * g) / (FOUR_PI * base * np.sqrt(base))


def cornette_shanks(cos_theta, g):
    """Cornette-Shanks phase function (a Mie-like Henyey-Greenstein variant), normalized for every g in (-1, 1)."""
    mu = np.clip(np.asarray(cos_theta, dtype=np.float64), -1.0, 1.0)
    base = 1.0 + g * g - 2.0 * g * mu
    return 3.0 * (1.0 - g * g) * (1.0 + mu * mu) / (8.0 * np.pi * (2.0 + g * g) * base * np.sqrt(base))


def phase(cos_theta, kind="isotropic", g=0.0):
    """Evaluate the phase function named ``kind`` (one of ``cavis.scene.PHASES``).

    Parameters
    ----------
    cos_theta : array_like
        Cosine of the angle between the light's direction of travel and the
        direction to the eye.
    kind : str
        ``"isotropic"``, ``"henyey-greenstein"`` or ``"cornette-shanks"``.
    g : float
        Asymmetry parameter in (-1, 1) (ignored by ``"isotropic"``).

    Returns
    -------
    numpy.ndarray
        Per steradian, float64.
    """
    if kind == "isotropic":
        return isotropic(cos_theta)
    if not -1.0 < g < 1.0:
        raise CavisError(f"phase: g must be in (-1, 1), got {g!r}")
    if kind == "henyey-greenstein":
        return henyey_greenstein(cos_theta, g)
    if kind == "cornette-shanks":
        return cornette_shanks(cos_theta, g)
    raise CavisError(f"phase: unknown phase function {kind!r} (known: {', '.join(PHASES)})")


def scene_phase(optics, cos_theta):
    """The phase function of a :class:`cavis.scene.Optics` at ``cos_theta``."""
    return phase(cos_theta, optics.phase, optics.g)


def mean_cosine(optics):
    """The mean cosine of the scattering angle of a :class:`cavis.scene.Optics`' phase function.

    ``2 pi int p(mu) mu dmu`` over [-1, 1], integrated in ``u = sin(theta / 2)``
    as :func:`phase_table` spaces it: g for Henyey-Greenstein, 0 isotropic,
    ``3 g (4 + g^2) / (5 (2 + g^2))`` for Cornette-Shanks.
    """
    if optics.phase == "isotropic":
        return 0.0
    u = np.linspace(0.0, 1.0, PHASE_TABLE_SIZE + 1)
    mu = 1.0 - 2.0 * u * u  # dmu = -4 u du
    return float(np.trapezoid(FOUR_PI * scene_phase(optics, mu) * mu * 2.0 * u, u))


#: Entries of :func:`phase_table`.
PHASE_TABLE_SIZE = 4096


def phase_table(optics, n=PHASE_TABLE_SIZE):
    """``4 pi p(theta)`` of a :class:`cavis.scene.Optics` at ``sin(theta / 2) = i / (n - 1)``, i = 0 .. n - 1.

    Spaced in ``sin(theta / 2)`` rather than in theta or ``cos(theta)``, so
    a forward peak of width ``1 - g`` keeps entries down to g = 0.999 for
    the default n (``cos(theta) = 1 - 2 u^2``). For the OpenGL shaders,
    which interpolate it linearly; the formulas stay here.

    Returns
    -------
    numpy.ndarray
        (n,) float64.
    """
    u = np.linspace(0.0, 1.0, n)
    return FOUR_PI * scene_phase(optics, 1.0 - 2.0 * u * u)
