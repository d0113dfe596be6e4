"""Bit-planes: one bit per lattice cell, 64 cells to a ``uint64`` word along x.

Public layout (what :func:`~cavis.automaton.pack` returns and ``CloudAutomaton.planes`` shows)
is a ``uint64`` array shaped ``(nz, ny, nw)`` with ``nw = ceil(nx / 64)``:
cell ``x = 64 * w + b`` of row ``(y, z)`` is bit ``b`` (least significant bit
= 0) of word ``w``. The pad bits ``x >= nx`` of the last word are always 0,
so they never leak into neighbors.

Internally the automaton stores each plane z-major, shaped
``(nz, nw + 1, ny + 2 * HALO)``: slice z holds its ``nw`` word rows (word
column ``w`` of every y, contiguous over y), then one guard row that stays 0,
and each row has ``HALO`` extra cells at both ends of y (zeros for boundary
``"zero"``, the wrapped cells for ``"periodic-xy"``). So every neighbor of
the rules is a fixed offset in the flattened plane (x carry between words:
one row; y: one word; z: one slice) and every operation of a step is one
NumPy call on a contiguous run of memory. :func:`public_view` turns an
internal plane into the public ``(nz, ny, nw)`` layout without copying.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from ..limits import HALO, WORD, words_per_row  # noqa: F401  (the layout, defined where the memory estimates are)


def pack(cells):
    """Pack a boolean lattice into bit-plane words.

    Parameters
    ----------
    cells : array_like of bool, shape (nx, ny, nz)

    Returns
    -------
    numpy.ndarray of uint64, shape (nz, ny, ceil(nx / 64))
        Cell ``x = 64 * w + b`` is bit ``b`` of word ``w``; pad bits are 0.

    Examples
    --------
    >>> import numpy as np
    >>> cells = np.zeros((70, 1, 1), bool); cells[[0, 65], 0, 0] = True
    >>> pack(cells)[0, 0].tolist()
    [1, 2]
    """
    cells = np.asarray(cells)
    if cells.ndim != 3 or min(cells.shape) < 1:
        raise CavisError(f"pack: expected a boolean array (nx, ny, nz) with sizes >= 1, got shape {cells.shape}")
    if cells.dtype != bool:
        raise CavisError(f"pack: expected a boolean array, got dtype {cells.dtype}")
    nx, ny, nz = cells.shape
    nw = words_per_row(nx)
    zyx = np.ascontiguousarray(cells.transpose(2, 1, 0))
    packed = np.packbits(zyx, axis=-1, bitorder="little")  # (nz, ny, ceil(nx / 8))
    raw = np.zeros((nz, ny, nw * 8), dtype=np.uint8)
    raw[..., : packed.shape[-1]] = packed
    return raw.view("<u8").astype(np.uint64, copy=False)


def unpack_zyx(words, nx):
    """Unpack bit-plane words into a boolean lattice in their own memory order.

    Parameters
    ----------
    words : array_like of uint64, shape (nz, ny, nw)
        As returned by :func:`~cavis.automaton.pack` (any strides).
    nx : int
        Cells per row; ``nw`` must equal ``ceil(nx / 64)``. Pad bits are ignored.

    Returns
    -------
    numpy.ndarray of bool, shape (nz, ny, nx)
        C-contiguous; ``unpack_zyx(w, nx)[z, y, x]`` is cell (x, y, z).
    """
    words = np.asarray(words)
    nx = int(nx)
    if words.ndim != 3 or nx < 1 or words.shape[-1] != words_per_row(nx):
        raise CavisError(
            f"unpack: words of shape {words.shape} do not hold rows of nx = {nx} cells "
            f"(need (nz, ny, {words_per_row(max(nx, 1))}))"
        )
    if words.dtype != np.uint64:
        raise CavisError(f"unpack: expected uint64 words, got dtype {words.dtype}")
    raw = np.ascontiguousarray(words, dtype="<u8").view(np.uint8)
    return np.unpackbits(raw, axis=-1, count=nx, bitorder="little").view(bool)


def unpack(words, nx):
    """Unpack bit-plane words into a boolean lattice shaped (nx, ny, nz).

    The parameters are those of :func:`~cavis.automaton.bitplane.unpack_zyx`; the result is its
    transpose, copied C-contiguous.
    """
    return np.ascontiguousarray(unpack_zyx(words, nx).transpose(2, 1, 0))


def to_internal(words, out):
    """Copy public words ``(nz, ny, nw)`` into the real part of an internal plane ``out``."""
    ny, nw = words.shape[1:]
    out[:, :nw, HALO : HALO + ny] = words.transpose(0, 2, 1)


def public_view(plane, ny):
    """Return the public ``(nz, ny, nw)`` view of an internal plane ``(nz, nw + 1, ny + 2 * HALO)``."""
    return plane[:, :-1, HALO : HALO + ny].transpose(0, 2, 1)
