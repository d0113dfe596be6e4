"""The light reaching each metaball: the three sun passes (NumPy).

``E_i``, the sun's RGB times a transmittance ``T_i`` in [0, 1], by ``scene.render.sun_pass``
(docs/method.md, 'The sun pass', defines the three and how they differ in self-shadowing):
``"paper"`` and ``"slabs"`` read the sun-view buffer of :mod:`cavis.render.sunview`, computed
without a loop (``_buffer_reads``: a k-d tree finds the billboards covering each reader's
pixel center, and their log A are summed); ``"exact"`` sums partial chords
(:func:`optical_depth_to_sun` for any points, which the ground truth uses; a convolution of the q
grid with a stencil for a set on a lattice). Billboard A values come from
:class:`cavis.render.texture.BillboardTextures`.
"""

from __future__ import annotations


import numpy as np
from scipy.spatial import cKDTree

from ..errors import CavisError
from ..metaball import chord_integral, partial_chord_integral
from ..scene import SUN_PASSES, SUN_READS  # noqa: F401  (the passes and reads this module does, read here by its callers)
from .setcache import per_set
from .sun import light_direction, sun_irradiance
from .sunview import SunView, sun_basis
from .texture import BillboardTextures


POINT_CHUNK = 1 << 16
"""Points per k-d tree query in :func:`optical_depth_to_sun` (bounds memory)."""


class SunColumns:
    """The metaballs seen along the sun: a k-d tree on their sun-plane coordinates.

    Parameters
    ----------
    centers : numpy.ndarray
        (N, 3) world positions.
    q : numpy.ndarray
        (N,) center densities.
    radius : float
        Metaball radius D.
    direction : array_like
        The light's direction of travel d.
    """

    def __init__(self, centers, q, radius, direction):
        self.d, self.right, self.up = sun_basis(direction)
        self.centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        self.q = np.asarray(q, dtype=np.float64)
        self.radius = float(radius)
        self.ab = np.stack([self.centers @ self.right, self.centers @ self.up], axis=1)
        self.t = self.centers @ self.d
        self.tree = cKDTree(self.ab) if len(self.ab) else None

    def optical_depth(self, points):
        """Optical depth per unit kappa from each point (M, 3) to the sun.

        Returns
        -------
        numpy.ndarray
            (M,) float64, ``sum_j q_j partial_chord_integral(s_j, t - t_j, D)``.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        tau = np.zeros(len(points))
        if self.tree is None or not len(points):
            return tau
        for start in range(0, len(points), POINT_CHUNK):
            p = points[start : start + POINT_CHUNK]
            ab = np.stack([p @ self.right, p @ self.up], axis=1)
            pairs = cKDTree(ab).sparse_distance_matrix(self.tree, self.radius, output_type="ndarray")
            i, j, s = pairs["i"], pairs["j"], pairs["v"]
            t = p[i] @ self.d - self.t[j]
            keep = t > -self.radius  # the point lies past j's entry plane
            i, j, s, t = i[keep], j[keep], s[keep], t[keep]
            tau[start : start + len(p)] = np.bincount(
                i, weights=self.q[j] * partial_chord_integral(s, t, self.radius), minlength=len(p)
            )
        return tau


def optical_depth_to_sun(points, metaballs, direction):
    """Exact optical depth per unit kappa from ``points`` (M, 3) to the sun (partial chords).

    Parameters
    ----------
    points : array_like
        (M, 3) world positions.
    metaballs : cavis.metaball.MetaballSet
    direction : array_like
        The light's direction of travel d.

    Returns
    -------
    numpy.ndarray
        (M,) float64; multiply by kappa for the optical depth.
    """
    return SunColumns(metaballs.centers, metaballs.q, metaballs.radius, direction).optical_depth(points)


def sun_stencil(spacing, radius, d, extent, shift=(0.0, 0.0, 0.0)):
    """The sun stencil of a lattice: offsets and their partial chords.

    For a receiver at lattice coordinates ``i + shift`` and a caster on
    lattice point j, with ``delta = i - j``, the world offset is
    ``w = h (delta + shift)``, ``t = w . d`` and ``s = |w - t d|`` depend
    only on delta, so every pair with the same offset contributes
    ``q_j * P(delta)`` with ``P = partial_chord_integral(s, t, D)``.

    Parameters
    ----------
    spacing : float
        Lattice spacing h.
    radius : float
        D.
    d : numpy.ndarray
        Unit direction of travel of the light.
    extent : array_like of int
        Largest ``|delta|`` per axis (receivers and casters both in range).
    shift : array_like of float
        Receivers' offset from their lattice point, in cells (0 for centers).

    Returns
    -------
    delta : numpy.ndarray
        (K, 3) int64 offsets with P > 0.
    p : numpy.ndarray
        (K,) their partial chords.
    """
    h = float(spacing)
    extent = np.asarray(extent, dtype=np.int64)
    shift = np.asarray(shift, dtype=np.float64)
    with np.errstate(divide="ignore"):
        reach = np.where(np.abs(d) > 0, ((extent + 1) * h + radius) / np.abs(d), np.inf)
    lam = np.array([-radius, min(float(reach.min()), float(np.sum((extent + 1) * h * np.abs(d))) + radius)])
    ends = np.outer(lam, d)  # the column's two ends, world offsets
    lo = np.maximum(np.floor((ends.min(axis=0) - radius) / h - shift), -extent).astype(np.int64)
    hi = np.minimum(np.ceil((ends.max(axis=0) + radius) / h - shift), extent).astype(np.int64)
    axes = [np.arange(a, b + 1) for a, b in zip(lo, hi)]
    delta = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    world = h * (delta + shift)
    t = world @ d
    s = np.linalg.norm(world - t[:, None] * d, axis=1)
    keep = (s < radius) & (t > -radius)
    p = partial_chord_integral(s[keep], t[keep], radius)
    return delta[keep][p > 0], p[p > 0]


def stencil_sum(q, delta, p, first, count):
    """``tau[i] = sum over delta of q[i - delta] p(delta)`` for receivers ``first + [0, count)`` per axis.

    A convolution of the q grid with the stencil (direct or FFT, as SciPy
    chooses); receivers outside the reach of every caster get 0.

    Parameters
    ----------
    q : numpy.ndarray
        (nx, ny, nz) center densities on the lattice.
    delta, p : numpy.ndarray
        The stencil of :func:`sun_stencil`.
    first, count : sequence of int
        Receivers' first lattice index (may be negative) and number per axis.

    Returns
    -------
    numpy.ndarray
        Shape ``count``, float64, >= 0.
    """
    from scipy.signal import convolve

    out = np.zeros(tuple(int(c) for c in count))
    if not len(p):
        return out
    lo = delta.min(axis=0)
    kernel = np.zeros(tuple(delta.max(axis=0) - lo + 1))
    kernel[tuple((delta - lo).T)] = p
    full = convolve(q, kernel, mode="full")  # full[m] = sum_k q[m - k] kernel[k], so tau[i] = full[i - lo]
    src, dst = [], []
    for a, n, f, m in zip(first, count, full.shape, lo):
        s0 = int(a) - int(m)
        a0, a1 = max(s0, 0), min(s0 + int(n), f)
        if a1 <= a0:
            return out
        src.append(slice(a0, a1))
        dst.append(slice(a0 - s0, a1 - s0))
    out[tuple(dst)] = full[tuple(src)]
    return np.maximum(out, 0.0)


#: lattice points beyond each side of the lattice that :func:`lattice_depth` covers
LATTICE_MARGIN = 4

def lattice_depth(metaballs, d):
    """Optical depth per unit kappa at the lattice points of a lattice set, q convolved with the sun stencil.

    Over the lattice widened by :data:`LATTICE_MARGIN` points on every side
    (point ``[m, m, m]`` is lattice index (0, 0, 0)), where the light
    volume's grids, which have the lattice points and a margin, also read it
    (``cavis.render.grid.depth_grid``). Cached per set and
    direction (:func:`cavis.render.setcache.per_set`): a frame's sun pass,
    light volume and diffusion of multiple scattering share one convolution.

    Returns
    -------
    numpy.ndarray
        ``lattice.shape + 2 LATTICE_MARGIN`` float64, >= 0.
    """
    lat = metaballs.lattice

    def convolve():
        m = LATTICE_MARGIN
        delta, p = sun_stencil(lat.spacing, metaballs.radius, d, np.asarray(lat.shape) - 1 + m)
        tau = stencil_sum(metaballs.q_lattice(), delta, p, (-m, -m, -m), np.asarray(lat.shape) + 2 * m)
        tau.setflags(write=False)  # shared: read it, never write it
        return tau

    return per_set(metaballs, "lattice depth", tuple(np.round(np.asarray(d, dtype=np.float64), 12)), convolve)


def _lattice_optical_depth(metaballs, d):
    """Optical depth per unit kappa at the centers of a lattice set (:func:`lattice_depth`)."""
    m, n = LATTICE_MARGIN, metaballs.lattice.shape
    tau = lattice_depth(metaballs, d)[m : m + n[0], m : m + n[1], m : m + n[2]]
    return tau.ravel()[metaballs.lattice_index]


def _buffer_reads(frame, centers, q, radius, textures, rank, strict):
    """Transmittance read at each center's pixel after the billboards of lower ``rank`` are drawn.

    ``strict``: only billboards with rank < the reader's (else <=).
    """
    n = len(centers)
    pi, pj = frame.pixel_of(centers)
    pa, pb = frame.pixel_center(pi, pj)
    a, b, _ = frame.coords(centers)
    reads = cKDTree(np.stack([pa, pb], axis=1))
    bills = cKDTree(np.stack([a, b], axis=1))
    pairs = reads.sparse_distance_matrix(bills, radius, p=np.inf, output_type="ndarray")
    i, j = pairs["i"], pairs["j"]
    keep = rank[j] < rank[i] if strict else rank[j] <= rank[i]
    i, j = i[keep], j[keep]
    _, log_a = textures.sample(q[j], pa[i] - a[j], pb[i] - b[j])
    return np.exp(np.bincount(i, weights=log_a, minlength=n))


def exact_transmittance(metaballs, direction, kappa, self_shadow=True):
    """The ``"exact"`` sun pass: ``T_i = exp(-kappa tau_i)`` at each center (N,), partial chords.

    Parameters
    ----------
    metaballs : cavis.metaball.MetaballSet
    direction : array_like
        The light's direction of travel d.
    kappa : float
        Extinction coefficient.
    self_shadow : bool
        Include metaball i's own half chord ``q_i chord_integral(0, D) / 2``
        in ``tau_i`` (the exact transmittance to the center), or leave it out.
    """
    d = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
    if len(metaballs) == 0:
        return np.zeros(0)
    if getattr(metaballs, "lattice", None) is not None:
        tau = _lattice_optical_depth(metaballs, d)
    else:
        tau = SunColumns(metaballs.centers, metaballs.q, metaballs.radius, d).optical_depth(metaballs.centers)
    if not self_shadow:
        own = np.asarray(metaballs.q, dtype=np.float64) * (0.5 * chord_integral(0.0, float(metaballs.radius)))
        tau = np.maximum(tau - own, 0.0)  # >= 0 up to rounding
    return np.exp(-kappa * tau)


def sun_transmittance(metaballs, scene):
    """Transmittance ``T_i`` from the sun to each metaball's center (N,), by ``scene.render.sun_pass``.

    Parameters
    ----------
    metaballs : cavis.metaball.MetaballSet
    scene : cavis.scene.Scene
        Reads ``optics.kappa``, ``sun``, and ``render.sun_pass``,
        ``sun_read``, ``slabs``, ``sun_resolution``, ``levels``,
        ``texture_size``.

    Returns
    -------
    numpy.ndarray
        (N,) float64 in [0, 1].
    """
    opts = scene.render
    kappa = scene.optics.kappa
    centers = np.asarray(metaballs.centers, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(metaballs.q, dtype=np.float64)
    radius = float(metaballs.radius)
    d = light_direction(scene.sun)
    if not len(centers):
        return np.zeros(0)
    if opts.sun_pass == "exact":
        return exact_transmittance(metaballs, d, kappa, opts.self_shadow)
    frame = SunView.from_centers(d, centers, radius, opts.sun_resolution)
    textures = BillboardTextures(radius, kappa, opts.levels, opts.texture_size)
    if opts.sun_pass == "paper":
        order = frame.order(centers)
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        return _buffer_reads(frame, centers, q, radius, textures, rank, strict=opts.sun_read == "before")
    if opts.sun_pass == "slabs":
        return _buffer_reads(frame, centers, q, radius, textures, slab_index(frame, centers, opts.slabs), True)
    raise CavisError(f"render.sun_pass: unknown sun pass {opts.sun_pass!r} (known: {', '.join(SUN_PASSES)})")


def slab_index(frame, centers, slabs):
    """Slab 0..K-1 of each center: K equal slabs of sun depth, nearest the sun first."""
    _, _, t = frame.coords(centers)
    lo, width = t.min(), (t.max() - t.min()) / slabs
    if width <= 0:
        return np.zeros(len(t), dtype=np.int64)
    return np.minimum(np.floor((t - lo) / width), slabs - 1).astype(np.int64)


def sun_light(metaballs, scene):
    """Light ``E`` reaching each metaball's center, (N, 3) float64 linear RGB: the sun's irradiance times ``T_i``."""
    return sun_transmittance(metaballs, scene)[:, None] * sun_irradiance(scene.sun)
