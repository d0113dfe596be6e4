"""Billboard color R and transmittance A at points of a billboard (NumPy).

Shared by the sun passes and the view pass of the NumPy billboard renderer, and the reference the
VTK shader reproduces (docs/method.md, 'The billboards'): in closed form (``levels is None``) at
the in-plane distance ``s = hypot(x, y)`` from the center, or from the quantized textures of
:func:`cavis.metaball.billboard_texture` sampled like OpenGL's ``GL_LINEAR`` with
``GL_CLAMP_TO_EDGE`` at ``u = (x / D + 1) / 2``, ``v = (y / D + 1) / 2`` (texel space
``u * size - 0.5``), R and A filtered separately. Logarithms of A are returned (clamped at
:data:`LOG_A_MIN`) so that products of many small transmittances become sums without underflow.
"""

from __future__ import annotations

import numpy as np

from .. import metaball

LOG_A_MIN = -1e4
"""Lower clamp of log A (A below exp(-10000) is exactly 0 in any float)."""


def _bilinear(textures, level, u, v):
    """GL_LINEAR + clamp-to-edge lookup of ``textures[level]`` at (u, v) in [0, 1]."""
    size = textures.shape[-1]
    x = u * size - 0.5
    y = v * size - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx, fy = x - x0, y - y0
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa, xb = np.clip(x0, 0, size - 1), np.clip(x0 + 1, 0, size - 1)
    ya, yb = np.clip(y0, 0, size - 1), np.clip(y0 + 1, 0, size - 1)
    t = textures
    top = t[level, ya, xa] * (1.0 - fx) + t[level, ya, xb] * fx
    bottom = t[level, yb, xa] * (1.0 - fx) + t[level, yb, xb] * fx
    return top * (1.0 - fy) + bottom * fy


class BillboardTextures:
    """R and log A of billboards, analytic or from the quantized textures.

    Parameters
    ----------
    radius : float
        Metaball radius D.
    kappa : float
        Extinction coefficient.
    levels : int or None
        Quantization levels of q (None: analytic, unquantized).
    size : int
        Texture side in texels (quantized mode).
    """

    def __init__(self, radius, kappa, levels, size):
        self.radius = float(radius)
        self.kappa = float(kappa)
        self.levels = levels
        self.size = int(size)
        if levels is not None:
            r, a = metaball.billboard_texture(self.size, self.radius, self.kappa, levels=levels)
            self.r_textures = np.asarray(r, dtype=np.float64)
            self.a_textures = np.asarray(a, dtype=np.float64)

    def sample_radial(self, q, s):
        """Analytic mode only: R and log A at distance ``s`` from the center (see :meth:`sample`)."""
        r = q * metaball.chord_integral(s, self.radius)
        return r, np.maximum(-self.kappa * r, LOG_A_MIN)

    def sample(self, q, x, y):
        """R and log A of billboards of center density ``q`` at in-plane offsets ``(x, y)``.

        Parameters
        ----------
        q : numpy.ndarray
            Center density of each sample's billboard.
        x, y : numpy.ndarray
            Offsets from the billboard's center along its s and t axes, world
            units, within [-D, D] (the billboard square).

        Returns
        -------
        r, log_a : numpy.ndarray
            float64, broadcast shape of the inputs; ``log_a`` <= 0, >= :data:`LOG_A_MIN`.
        """
        if self.levels is None:
            return self.sample_radial(q, np.hypot(x, y))
        level, _ = metaball.quantize_q(q, self.levels)
        u = 0.5 * (x / self.radius + 1.0)
        v = 0.5 * (y / self.radius + 1.0)
        r = _bilinear(self.r_textures, level, u, v)
        a = _bilinear(self.a_textures, level, u, v)
        with np.errstate(divide="ignore"):
            log_a = np.maximum(np.log(a), LOG_A_MIN)
        return r, log_a
