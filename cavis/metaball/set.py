"""The metaballs of one cloud state: centers, center densities q, one radius D.

:class:`MetaballSet` is what every renderer and view takes. Built from an
automaton's ``cld`` bits (:meth:`~cavis.metaball.MetaballSet.from_lattice`) it remembers the
lattice geometry, which gives a fast exact density grid and lets two states
be blended for frames between automaton steps (:meth:`~cavis.metaball.MetaballSet.interpolate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import CavisError
from ..limits import check_memory
from ._validate import as_real_array, check_radius
from .center import center_density
from .density import LatticeEvaluator, TreeEvaluator, density_on_lattice_grid
from .wyvill import field_integral


@dataclass(frozen=True)
class LatticeGeometry:
    """Where a lattice sits: point ``[i, j, k]`` is at ``origin + spacing * (i, j, k)``.

    Attributes
    ----------
    shape : tuple of int
        (nx, ny, nz).
    spacing : float
        Cell spacing h in world units.
    origin : tuple of float
        World position of point [0, 0, 0].
    """

    shape: tuple[int, int, int]
    spacing: float
    origin: tuple[float, float, float]

    @classmethod
    def coerce(cls, value):
        """Return ``value`` (a LatticeGeometry or a (shape, spacing, origin) triple) validated."""
        if isinstance(value, cls):
            shape, spacing, origin = value.shape, value.spacing, value.origin
        else:
            try:
                shape, spacing, origin = value
            except (TypeError, ValueError):
                raise CavisError("lattice must be a LatticeGeometry or (shape, spacing, origin)") from None
        try:
            shape = tuple(int(n) for n in shape)
        except (TypeError, ValueError):
            raise CavisError(f"lattice shape must be 3 integers, got {shape!r}") from None
        if len(shape) != 3 or min(shape) < 1:
            raise CavisError(f"lattice shape must be 3 integers >= 1, got {shape}")
        spacing = check_radius(spacing, "spacing")
        origin = as_real_array(origin, "origin")
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise CavisError(f"origin must be 3 finite numbers, got {origin.tolist()}")
        return cls(shape, spacing, tuple(float(x) for x in origin))

    def positions(self, flat_index):
        """World positions (N, 3) of lattice points given by C-order flat indices."""
        ijk = np.stack(np.unravel_index(flat_index, self.shape), axis=-1)
        return np.asarray(self.origin) + self.spacing * ijk


def _readonly(arr):
    arr.flags.writeable = False
    return arr


class MetaballSet:
    """Metaballs with centers, center densities q and a common radius D.

    The density is eq. 6 (docs/method.md, 'The continuous density').

    Parameters
    ----------
    centers : array_like, shape (N, 3)
        Centers in world units.
    q : array_like, shape (N,)
        Center densities, each in (0, 1].
    radius : float
        Effective radius D in world units, > 0.
    lattice : LatticeGeometry or (shape, spacing, origin), optional
        The lattice the centers sit on (each center must be a lattice
        point, each at most once); enables :meth:`density_grid` and
        :meth:`interpolate`.

    Attributes
    ----------
    centers : numpy.ndarray, shape (N, 3), float64, read-only
    q : numpy.ndarray, shape (N,), float64, read-only
    radius : float
    lattice : LatticeGeometry or None
    lattice_index : numpy.ndarray of int64 or None
        C-order flat index of each center's lattice point.

    Raises
    ------
    CavisError
        On wrong shapes, non-finite centers, q outside (0, 1], a bad radius,
        or centers that are not distinct points of the given lattice.
    """

    def __init__(self, centers, q, radius, *, lattice=None):
        self.radius = check_radius(radius)
        centers = as_real_array(centers, "centers")
        if centers.ndim != 2 or centers.shape[1] != 3:
            raise CavisError(f"centers must have shape (N, 3), got {centers.shape}")
        if not np.all(np.isfinite(centers)):
            raise CavisError("centers must be finite")
        q = as_real_array(q, "q")
        if q.shape != (centers.shape[0],):
            raise CavisError(f"q must have shape ({centers.shape[0]},) to match centers, got {q.shape}")
        if not np.all((q > 0) & (q <= 1)):
            raise CavisError("q must lie in (0, 1] (drop metaballs with q = 0)")
        self.centers = _readonly(np.array(centers, dtype=np.float64))
        self.q = _readonly(np.array(q, dtype=np.float64))
        self.lattice = None if lattice is None else LatticeGeometry.coerce(lattice)
        self.lattice_index = None if self.lattice is None else _readonly(self._index_on_lattice())
        self._evaluator = None

    def _index_on_lattice(self):
        lat = self.lattice
        ijk_float = (self.centers - np.asarray(lat.origin)) / lat.spacing
        ijk = np.rint(ijk_float)
        if len(ijk) and (np.abs(ijk - ijk_float).max() > 1e-9 or ijk.min() < 0 or np.any(ijk.max(axis=0) >= lat.shape)):
            raise CavisError("centers must be points of the given lattice")
        flat = np.ravel_multi_index(tuple(ijk.astype(np.int64).T), lat.shape).astype(np.int64)
        if len(np.unique(flat)) != len(flat):
            raise CavisError("centers must be distinct lattice points")
        return flat

    # ------------------------------------------------------------------ build
    @classmethod
    def _on_lattice(cls, lattice, flat, q, radius):
        """A set from validated flat indices and q > 0 (no re-checking)."""
        obj = cls.__new__(cls)
        obj.radius = radius
        obj.lattice = lattice
        obj.lattice_index = _readonly(np.asarray(flat, dtype=np.int64))
        obj.centers = _readonly(lattice.positions(obj.lattice_index).astype(np.float64))
        obj.q = _readonly(np.asarray(q, dtype=np.float64))
        obj._evaluator = None
        return obj

    @classmethod
    def from_lattice(cls, cld, radius, spacing=1.0, origin=(0.0, 0.0, 0.0)):
        """One metaball per lattice point, q from eq. 7, q = 0 dropped.

        Parameters
        ----------
        cld : array_like, shape (nx, ny, nz)
            Cloud bits (bool or 0/1).
        radius : float
            Effective radius D in world units (D / spacing cells in eq. 7).
        spacing : float
            Lattice spacing h in world units.
        origin : sequence of 3 float
            World position of lattice point [0, 0, 0].

        Returns
        -------
        MetaballSet
            Metaballs in C order of (i, j, k), with ``lattice`` recorded.

        Examples
        --------
        >>> cld = np.zeros((4, 4, 4), bool); cld[1, 1, 1] = True
        >>> len(MetaballSet.from_lattice(cld, 1.5))  # the cell and its 18 neighbors within 1.5
        19
        """
        radius = check_radius(radius)
        spacing = check_radius(spacing, "spacing")
        q = center_density(cld, radius / spacing)
        lattice = LatticeGeometry.coerce((q.shape, spacing, origin))
        flat = np.flatnonzero(q)
        return cls._on_lattice(lattice, flat, q.ravel()[flat], radius)

    @classmethod
    def empty(cls, radius):
        """A set with no metaballs (renders as clear sky).

        Parameters
        ----------
        radius : float
            Effective radius D in world units.

        Returns
        -------
        MetaballSet
        """
        return cls(np.zeros((0, 3)), np.zeros(0), radius)

    @classmethod
    def interpolate(cls, a, b, w):
        """The set between two states of one lattice: q = (1 - w) q_a + w q_b.

        Parameters
        ----------
        a, b : MetaballSet
            Sets on the same lattice geometry with the same radius (e.g.
            consecutive automaton steps, both from :meth:`from_lattice`).
        w : float
            Weight in [0, 1]: 0 gives ``a``, 1 gives ``b``.

        Returns
        -------
        MetaballSet
            Over the union of both sets' lattice points in C order, metaballs
            whose interpolated q is 0 dropped.

        Raises
        ------
        CavisError
            If w is outside [0, 1] or the sets do not share a lattice and radius.
        """
        try:
            w = float(w)
        except (TypeError, ValueError):
            raise CavisError(f"w must be a number in [0, 1], got {w!r}") from None
        if not 0.0 <= w <= 1.0:
            raise CavisError(f"w must lie in [0, 1], got {w!r}")
        if a.lattice is None or b.lattice is None or a.lattice != b.lattice:
            raise CavisError("interpolate needs two sets on the same lattice (shape, spacing, origin)")
        if a.radius != b.radius:
            raise CavisError(f"interpolate needs equal radii, got {a.radius} and {b.radius}")
        flat = np.union1d(a.lattice_index, b.lattice_index)
        qa = np.zeros(len(flat))
        qb = np.zeros(len(flat))
        qa[np.searchsorted(flat, a.lattice_index)] = a.q
        qb[np.searchsorted(flat, b.lattice_index)] = b.q
        q = (1.0 - w) * qa + w * qb
        keep = q > 0
        return cls._on_lattice(a.lattice, flat[keep], np.minimum(q[keep], 1.0), a.radius)

    # --------------------------------------------------------------- queries
    def __len__(self):
        return len(self.q)

    def __repr__(self):
        where = "" if self.lattice is None else f", lattice {self.lattice.shape} spacing {self.lattice.spacing}"
        return f"MetaballSet({len(self)} metaballs, radius {self.radius}{where})"

    def bounds(self):
        """Axis-aligned box of all metaballs, grown by D.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            ``(lo, hi)``, each shape (3,); for an empty set ``lo = +inf`` and
            ``hi = -inf`` (the empty box).
        """
        if len(self) == 0:
            return np.full(3, np.inf), np.full(3, -np.inf)
        return self.centers.min(axis=0) - self.radius, self.centers.max(axis=0) + self.radius

    def total_mass(self):
        """Integral of the density over all space: sum(q) times one metaball's integral."""
        return float(self.q.sum()) * field_integral(self.radius)

    def q_lattice(self):
        """The center densities scattered onto the lattice (0 where no metaball).

        Returns
        -------
        numpy.ndarray of float64, shape ``lattice.shape``

        Raises
        ------
        CavisError
            If the set has no lattice.
        """
        if self.lattice is None:
            raise CavisError("q_lattice needs a set built on a lattice")
        q = np.zeros(self.lattice.shape)
        q.ravel()[self.lattice_index] = self.q
        return q

    def density(self, points):
        """The density rho (eq. 6) at arbitrary points.

        Parameters
        ----------
        points : array_like, shape (M, 3) or (3,)
            World positions.

        Returns
        -------
        numpy.ndarray of float64, shape (M,); a numpy float for one point of shape (3,)
        """
        pts = as_real_array(points, "points")
        single = pts.shape == (3,)
        pts = pts.reshape(1, 3) if single else pts
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise CavisError(f"points must have shape (M, 3), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise CavisError("points must be finite")
        if self._evaluator is None:
            if self.lattice is None:
                self._evaluator = TreeEvaluator(self.centers, self.q, self.radius)
            else:
                lat = self.lattice
                self._evaluator = LatticeEvaluator(self.q_lattice(), self.radius / lat.spacing, np.asarray(lat.origin), lat.spacing)
        rho = self._evaluator(pts)
        return rho[0] if single else rho

    def density_grid(self, samples_per_cell=2):
        """Sample the density on a regular grid covering the lattice grown by D.

        Parameters
        ----------
        samples_per_cell : int
            Samples per lattice cell along each axis (>= 1); the grid's
            spacing is ``lattice.spacing / samples_per_cell`` and lattice
            points are grid points.

        Returns
        -------
        values : numpy.ndarray of float64, shape (Px, Py, Pz)
            rho at grid point [a, b, c] = ``origin + spacing * (a, b, c)``.
        origin : numpy.ndarray, shape (3,)
        spacing : float

        Raises
        ------
        CavisError
            If the set has no lattice or ``samples_per_cell`` is not an integer >= 1.
        """
        if self.lattice is None:
            raise CavisError("density_grid needs a set built on a lattice; use density(points)")
        if isinstance(samples_per_cell, bool) or not isinstance(samples_per_cell, (int, np.integer)) or samples_per_cell < 1:
            raise CavisError(f"samples_per_cell must be an integer >= 1, got {samples_per_cell!r}")
        lat = self.lattice
        reach = math.ceil(self.radius / lat.spacing)
        points = [(n - 1 + 2 * reach) * int(samples_per_cell) + 1 for n in lat.shape]
        # the grid and one temporary of its size, float64
        check_memory(16 * math.prod(points), f"samples_per_cell {samples_per_cell}: a density grid of "
                                             f"{'x'.join(map(str, points))} points")
        values, margin = density_on_lattice_grid(self.q_lattice(), self.radius / lat.spacing, int(samples_per_cell))
        step = lat.spacing / samples_per_cell
        origin = np.asarray(lat.origin) - margin * step
        return values, origin, step
