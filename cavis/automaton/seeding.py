"""Sparse random seeding: which cells turn hum, act, ext on in one step (PAPER.md section 3).

Each cell is chosen independently with its own probability p. The cost scales
with the number of cells that can be chosen, not with the lattice: a
Bernoulli(p_max) process over a list of candidates is drawn through its
geometric gaps (O(n p_max) random numbers), and a non-uniform p is reached by
thinning, keeping each candidate with probability p / p_max. Two strata keep
p_max tight: the support of the field (cells near a control point, with
their own values, only those with p > 0) and the background (the same p
everywhere else; drawn over the whole lattice, candidates that fall in the
support dropped). A zero background and no control points cost nothing.
"""

from __future__ import annotations

import numpy as np

#: channel order of the probabilities
CHANNELS = ("hum", "act", "ext")


def bernoulli_positions(rng, n, p):
    """Sorted positions in ``[0, n)``, each included independently with probability ``p``.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
    p : float
        In [0, 1].

    Returns
    -------
    numpy.ndarray of int64
    """
    if n <= 0 or p <= 0.0:
        return np.zeros(0, np.int64)
    if p >= 1.0:
        return np.arange(n, dtype=np.int64)
    with np.errstate(over="ignore", divide="ignore"):
        inv = 1.0 / np.log1p(-p)
    if not np.isfinite(inv):  # p below ~1e-308: no cell of any lattice is ever chosen in practice
        return np.zeros(0, np.int64)
    parts = []
    last = -1
    while True:
        expected = (n - 1 - last) * p
        k = int(expected + 5.0 * np.sqrt(expected) + 16)
        # geometric gaps by inversion: 1 + floor(log U / log(1 - p)), U in (0, 1]
        gaps = np.log(1.0 - rng.random(k))
        gaps *= inv
        np.minimum(gaps, n, out=gaps)  # beyond n is beyond n (and int64 cannot overflow)
        steps = gaps.astype(np.int64)
        steps += 1
        pos = last + np.cumsum(steps)
        if pos[-1] >= n:
            parts.append(pos[: np.searchsorted(pos, n)])
            break
        parts.append(pos)
        last = int(pos[-1])
    return np.concatenate(parts)


class SeedPlan:
    """What one field lets :meth:`draw` choose, precomputed once per field.

    Parameters
    ----------
    field : cavis.automaton.control.Field
    """

    def __init__(self, field):
        nx, ny, nz = field.shape
        self.n_cells = nx * ny * nz
        self.support = field.support
        self.background = [float(b) for b in field.background]
        self.strata = []
        for ch in range(3):
            p = field.values[:, ch]
            pos = p > 0
            cells, p = field.support[pos], p[pos]
            p_max = float(p.max()) if len(p) else 0.0
            uniform = len(p) == 0 or bool((p == p_max).all())
            self.strata.append((cells, p, p_max, uniform))

    @property
    def empty(self):
        """True when no cell can ever be chosen."""
        return all(b == 0 for b in self.background) and all(len(s[0]) == 0 for s in self.strata)

    def draw(self, rng):
        """Draw the chosen cells of each channel.

        Parameters
        ----------
        rng : numpy.random.Generator

        Returns
        -------
        list of 3 numpy.ndarray of int64
            Flat cell indices ``x + nx * (y + ny * z)`` for hum, act, ext.
        """
        out = []
        for ch in range(3):
            cells, p, p_max, uniform = self.strata[ch]
            pos = bernoulli_positions(rng, len(cells), p_max)
            if not uniform and len(pos):
                pos = pos[rng.random(len(pos)) * p_max < p[pos]]
            chosen = cells[pos]
            bg = self.background[ch]
            if bg > 0:
                extra = bernoulli_positions(rng, self.n_cells, bg)
                if len(self.support):
                    at = np.minimum(np.searchsorted(self.support, extra), len(self.support) - 1)
                    extra = extra[self.support[at] != extra]
                chosen = np.concatenate([chosen, extra])
            out.append(chosen)
        return out
