"""Connected clouds: components of ``cld`` under 6- or 26-connectivity.

A cell's neighbors are its 6 face neighbors, or all 26 cells of the 3x3x3 block around it
(:data:`CONNECTIVITIES`); clouds join across the x and y wrap of the ``"periodic-xy"``
boundary, z never wraps (docs/analysis.md, 'Statistics as tables'). The labeling is
``cc3d.connected_components`` (connected-components-3d); the wrap is joined afterwards on the
small graph of labels facing each other across the lattice's sides. Lattices are (nz, ny, nx).
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError

#: the neighborhoods that define one cloud: 6 (face neighbors, the default) or 26 (faces, edges, corners)
CONNECTIVITIES = (6, 26)


def check_connectivity(connectivity):
    """Return ``connectivity`` as an int of :data:`CONNECTIVITIES`; CavisError for any other value."""
    if isinstance(connectivity, bool) or connectivity not in CONNECTIVITIES:
        raise CavisError(f"connectivity must be {' or '.join(map(str, CONNECTIVITIES))}, got {connectivity!r}")
    return int(connectivity)


def _cc3d_labels(cc3d, cld, connectivity):
    """``cc3d.connected_components`` of ``cld``, padded with empty cells to at least 3 along every axis.

    connected-components-3d 4.1 mislabels thin lattices: with 26-connectivity
    a lattice 1 cell wide in two axes, or in one axis of 1 x 3 x 3, raises
    ``RuntimeError: maximum length exception``, and smaller ones print
    "Label cannot be mapped" errors. Empty cells join nothing, so the
    padded labels, cut back, are the lattice's own.
    """
    pad = [(0, max(0, 3 - n)) for n in cld.shape]
    if not any(after for _, after in pad):  # the common case: no copy
        return cc3d.connected_components(cld, connectivity=connectivity, return_N=True)
    labels, n = cc3d.connected_components(np.pad(cld, pad), connectivity=connectivity, return_N=True)
    return np.ascontiguousarray(labels[tuple(slice(0, size) for size in cld.shape)]), n


def _wrap_pairs(labels, connectivity):
    """The labels facing each other across the x and y wrap: two arrays of equal length.

    Across the x wrap, the cell (z, y) of the first x plane faces the cell
    (z + dz, y + dy) of the last one, for (dz, dy) = (0, 0) under
    6-connectivity and every dz, dy in -1..1 under 26 (y wrapping too, which
    joins the corners across both wraps); the same for y with x.
    """
    offsets = [(0, 0)] if connectivity == 6 else [(dz, d) for dz in (-1, 0, 1) for d in (-1, 0, 1)]
    nz = labels.shape[0]
    heads, tails = [], []
    for axis in (1, 2):  # y and x
        first = np.take(labels, 0, axis=axis)  # (nz, the other horizontal axis)
        last = np.take(labels, -1, axis=axis)
        for dz, d in offsets:
            shifted = np.roll(last, -d, axis=1)  # shifted[z, i] = last[z, i + d], wrapped
            a = first[max(0, -dz):nz - max(0, dz)]
            b = shifted[max(0, dz):nz - max(0, -dz)]
            both = (a > 0) & (b > 0)
            heads.append(a[both])
            tails.append(b[both])
    return np.concatenate(heads).astype(np.int64), np.concatenate(tails).astype(np.int64)


def label_zyx(cld, periodic=False, connectivity=6):
    """Label the clouds of a (nz, ny, nx) boolean lattice.

    Parameters
    ----------
    cld : numpy.ndarray of bool, shape (nz, ny, nx)
    periodic, connectivity
        As in :func:`~cavis.analysis.label_clouds`.

    Returns
    -------
    labels : numpy.ndarray of unsigned int, shape of ``cld``
        cc3d's labels 1..N before the wrap is joined (0 outside clouds).
    lut : numpy.ndarray of int64, shape (N + 1,)
        Cloud number 1..n of each label (``lut[0] = 0``): ``lut[labels]``
        labels the joined clouds.
    n : int
        Number of clouds.
    """
    import cc3d  # imported here: the command line reads CONNECTIVITIES without them
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    connectivity = check_connectivity(connectivity)
    labels, n = _cc3d_labels(cc3d, cld, connectivity)
    n = int(n)
    lut = np.arange(n + 1, dtype=np.int64)
    if not periodic or n == 0:
        return labels, lut, n
    heads, tails = _wrap_pairs(labels, connectivity)
    if heads.size == 0:
        return labels, lut, n
    graph = coo_matrix((np.ones(heads.size, np.int8), (heads - 1, tails - 1)), shape=(n, n))
    n, component = connected_components(graph, directed=False)
    lut[1:] = component + 1
    return labels, lut, int(n)


def label_clouds(cld, periodic=False, connectivity=6):
    """Label the connected clouds of a ``cld`` lattice.

    Parameters
    ----------
    cld : array_like of bool
        Shaped (nz, ny, nx).
    periodic : bool
        Join clouds that touch across the x and y wrap (the ``"periodic-xy"``
        boundary); z never wraps.
    connectivity : int
        6 (face neighbors) or 26 (faces, edges and corners).

    Returns
    -------
    labels : numpy.ndarray
        int64 array shaped like ``cld``: 0 outside clouds, 1..n inside.
    n : int
        Number of clouds.

    Examples
    --------
    >>> import numpy as np
    >>> cld = np.zeros((1, 1, 4), bool); cld[..., 0] = cld[..., 3] = True  # x = 0 and x = 3
    >>> label_clouds(cld)[1], label_clouds(cld, periodic=True)[1]
    (2, 1)
    """
    cld = np.asarray(cld)
    if cld.ndim != 3:
        raise CavisError(f"cld must be a 3-d array (nz, ny, nx), got shape {cld.shape}")
    labels, lut, n = label_zyx(np.ascontiguousarray(cld, dtype=bool), periodic, connectivity)
    return lut[labels], n


def cloud_sizes(cld, periodic=False, connectivity=6):
    """Return the size in cells of every connected cloud, largest first.

    Parameters
    ----------
    cld : array_like of bool
        Shaped (nz, ny, nx).
    periodic, connectivity
        As in :func:`label_clouds`.

    Returns
    -------
    numpy.ndarray
        int64 array, one entry per cloud.
    """
    labels, n = label_clouds(cld, periodic, connectivity)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    return np.sort(sizes)[::-1].astype(np.int64)
