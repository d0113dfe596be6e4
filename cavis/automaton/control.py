"""Probability fields from control points with keyframes (docs/method.md, 'Seeding and control points').

:func:`controls_at` interpolates the keyframes to a step; :func:`evaluate` gives the field of
the method's interpolant (Shepard weights with compact support, blended with the background
by the coverage) on the cells within some radius (the *support*; with an unlimited point that
is every cell) and the background elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import CavisError

#: cells evaluated at once (bounds the temporaries: cells x points x a few float64)
CHUNK = 1 << 16


@dataclass(frozen=True)
class Controls:
    """The control points at one automaton step.

    Attributes
    ----------
    position : numpy.ndarray, shape (m, 3)
        World positions.
    p : numpy.ndarray, shape (m, 3)
        (p_hum, p_act, p_ext) of each point.
    radius : numpy.ndarray, shape (m,)
        Radius of influence in world units, ``inf`` for unlimited.
    """

    position: np.ndarray
    p: np.ndarray
    radius: np.ndarray

    def same_as(self, other):
        """Whether ``other`` describes exactly the same points (so a field can be reused)."""
        return other is not None and all(
            np.array_equal(a, b) for a, b in ((self.position, other.position), (self.p, other.p), (self.radius, other.radius))
        )


def check_control(control):
    """Reject control points that give a radius in some keyframes but not in others.

    Parameters
    ----------
    control : sequence of cavis.scene.ControlPoint

    Raises
    ------
    CavisError
    """
    for c, cp in enumerate(control):
        given = {kf.radius is None for kf in cp.keyframes}
        if len(given) > 1:
            raise CavisError(f"seeding.control[{c}]: radius must be given in every keyframe or in none")


def controls_at(control, t):
    """Interpolate the control points to step ``t``.

    Parameters
    ----------
    control : sequence of cavis.scene.ControlPoint
        Keyframes sorted by step (as :func:`cavis.scene.load_scene` leaves them).
    t : float
        Automaton step.

    Returns
    -------
    Controls
    """
    m = len(control)
    pos = np.zeros((m, 3))
    p = np.zeros((m, 3))
    rad = np.full(m, np.inf)
    for c, cp in enumerate(control):
        kfs = cp.keyframes
        steps = [kf.step for kf in kfs]
        if t <= steps[0] or len(kfs) == 1:
            a, b, u = kfs[0], kfs[0], 0.0
        elif t >= steps[-1]:
            a, b, u = kfs[-1], kfs[-1], 0.0
        else:
            k = int(np.searchsorted(steps, t, side="right")) - 1
            a, b = kfs[k], kfs[k + 1]
            u = (t - a.step) / (b.step - a.step)
        pos[c] = (1 - u) * np.asarray(a.position, float) + u * np.asarray(b.position, float)
        p[c] = [(1 - u) * getattr(a, n) + u * getattr(b, n) for n in ("p_hum", "p_act", "p_ext")]
        if a.radius is not None:
            rad[c] = (1 - u) * a.radius + u * b.radius
    return Controls(pos, np.clip(p, 0.0, 1.0), rad)


@dataclass(frozen=True)
class Field:
    """A probability field on the lattice: values on the support, background elsewhere.

    Attributes
    ----------
    shape : tuple of int
        (nx, ny, nz).
    support : numpy.ndarray of int64
        Sorted flat indices ``x + nx * (y + ny * z)`` of the cells within some
        point's radius.
    values : numpy.ndarray, shape (len(support), 3)
        (p_hum, p_act, p_ext) at those cells.
    background : numpy.ndarray, shape (3,)
        The probabilities everywhere else.
    """

    shape: tuple
    support: np.ndarray
    values: np.ndarray
    background: np.ndarray

    def dense(self):
        """Return the field on every cell, shape (nx, ny, nz, 3) (for tests and views)."""
        nx, ny, nz = self.shape
        out = np.empty((nx * ny * nz, 3))
        out[:] = self.background
        out[self.support] = self.values
        return out.reshape(nz, ny, nx, 3).transpose(2, 1, 0, 3)


def region_cells(center, radius, shape, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """The cells within one control point's radius of influence.

    Parameters
    ----------
    center : sequence of float
        World position of the point.
    radius : float
        Radius of influence in world units (``inf``: every cell).
    shape : tuple of int
        (nx, ny, nz).
    spacing, origin
        The lattice's geometry: cell (i, j, k) sits at ``origin + spacing * (i, j, k)``.

    Returns
    -------
    numpy.ndarray of int64
        Sorted flat indices ``x + nx * (y + ny * z)`` of the cells at a
        distance strictly less than ``radius``.
    """
    nx, ny, nz = shape
    if np.isinf(radius):
        return np.arange(nx * ny * nz, dtype=np.int64)
    axes = []
    for a in range(3):
        lo = max(int(np.ceil((center[a] - radius - origin[a]) / spacing)), 0)
        hi = min(int(np.floor((center[a] + radius - origin[a]) / spacing)), shape[a] - 1)
        if hi < lo:
            return np.zeros(0, np.int64)
        axes.append(np.arange(lo, hi + 1))
    k, j, i = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x fastest: sorted flat indices
    d2 = sum(((idx * spacing + origin[a]) - center[a]) ** 2 for a, idx in enumerate((i, j, k)))
    inside = d2 < radius * radius
    return (i[inside] + nx * (j[inside] + ny * k[inside])).astype(np.int64)


def _support(controls, shape, spacing, origin):
    parts = [region_cells(c, r, shape, spacing, origin) for c, r in zip(controls.position, controls.radius)]
    if not parts:
        return np.zeros(0, np.int64)
    return np.unique(np.concatenate(parts))


def evaluate(controls, background, shape, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """Evaluate the probability field on the lattice.

    Parameters
    ----------
    controls : Controls
    background : sequence of 3 float
        (p_hum, p_act, p_ext) far from every point.
    shape : tuple of int
        (nx, ny, nz).
    spacing : float
        Cell spacing h.
    origin : sequence of 3 float
        World position of cell (0, 0, 0).

    Returns
    -------
    Field
    """
    shape = tuple(int(s) for s in shape)
    nx, ny, _ = shape
    bg = np.asarray(background, float)
    origin = np.asarray(origin, float)
    support = _support(controls, shape, spacing, origin)
    values = np.empty((len(support), 3))
    inv_r = 1.0 / controls.radius  # 0 for unlimited points
    for s0 in range(0, len(support), CHUNK):
        cells = support[s0 : s0 + CHUNK]
        xyz = np.stack([cells % nx, (cells // nx) % ny, cells // (nx * ny)], axis=1) * spacing + origin
        d = np.sqrt(((xyz[:, None, :] - controls.position[None, :, :]) ** 2).sum(-1))  # (n, m)
        inside = d < controls.radius
        with np.errstate(divide="ignore"):
            w = np.where(inside, (1.0 / d - inv_r) ** 2, 0.0)
        at_point = d == 0
        hit = at_point.any(axis=1)
        w[hit] = at_point[hit]
        a = np.clip(d * inv_r, 0.0, 1.0)
        alpha = np.where(inside, 1.0 - a * a * (3.0 - 2.0 * a), 0.0).max(axis=1)
        wsum = w.sum(axis=1, keepdims=True)
        # wsum is 0 only where rounding put a cell exactly on every radius (alpha = 0 there)
        shepard = np.where(wsum > 0, (w @ controls.p) / np.where(wsum > 0, wsum, 1.0), bg)
        values[s0 : s0 + CHUNK] = alpha[:, None] * shepard + (1.0 - alpha[:, None]) * bg
    return Field(shape, support, np.clip(values, 0.0, 1.0), bg)
