"""Sparse random seeding: which cells turn hum, act, ext on in one step
(docs/method.md, 'Seeding and control points': geometric gaps, thinning, bands).

The cost scales with the number of cells that can be chosen (O(n p_max) random numbers), not
with the lattice. Two strata keep p_max tight: the support of the field (cells near a control
point, only those with p > 0) and the background (drawn over the whole lattice, candidates in
the support dropped). A zero background and no control points cost nothing.
"""

from __future__ import annotations

import math

import numpy as np

from . import rules
from .bitplane import HALO, words_per_row

#: channel order of the probabilities
CHANNELS = ("hum", "act", "ext")
#: bands of p (each within a factor 2) the support is drawn in, see SeedPlan._banded
BANDS = 20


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
    log_q = math.log1p(-p)
    if log_q == 0.0:  # p below ~1e-308: no cell of any lattice is ever chosen in practice
        return np.zeros(0, np.int64)
    inv = 1.0 / log_q
    parts = []
    last = -1
    while True:
        expected = (n - 1 - last) * p
        k = int(expected + 5.0 * math.sqrt(expected) + 16)
        # geometric gaps by inversion: 1 + floor(log U / log(1 - p)), U = 1 - random() in (0, 1]
        gaps = rng.random(k)
        np.subtract(1.0, gaps, out=gaps)
        np.log(gaps, out=gaps)  # >= log(2**-53) > -37
        np.multiply(gaps, inv, out=gaps)
        np.add(gaps, 1.0, out=gaps)
        if -37.0 * inv > n:  # a gap past n is past n (and int64 cannot overflow)
            np.minimum(gaps, n + 1.0, out=gaps)
        pos = gaps.astype(np.int64)
        np.cumsum(pos, out=pos)
        pos += last
        if pos[-1] >= n:
            parts.append(pos[: np.searchsorted(pos, n)])
            break
        parts.append(pos)
        last = int(pos[-1])
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


class SeedPlan:
    """What one field lets :meth:`draw` choose, precomputed once per field.

    Parameters
    ----------
    field : cavis.automaton.control.Field
    """

    def __init__(self, field):
        nx, ny, nz = field.shape
        self.n_cells = nx * ny * nz
        self._layer = layer = nx * ny
        support = field.support.astype(np.int64)
        z, r = np.divmod(support, layer)
        cand, prob, where = [], [], []
        for ch in range(3):
            p = field.values[:, ch]
            keep = p > 0
            cand.append(r[keep] + layer * (ch + 3 * z[keep]))
            prob.append(p[keep])
            where.append(r + layer * (ch + 3 * z))
        order = np.argsort(np.concatenate(cand), kind="stable")
        self._cand = np.concatenate(cand)[order]
        self._prob = np.concatenate(prob)[order]
        self._bands = self._banded(self._prob)
        self._support = np.sort(np.concatenate(where))  # every channel of every support cell
        bg = [float(b) for b in field.background]
        self._bg_channels = np.array([ch for ch in range(3) if bg[ch] > 0], np.int64)
        self._bg = np.array([bg[ch] for ch in self._bg_channels])
        self._bg_max = float(self._bg.max()) if len(self._bg) else 0.0
        self._bg_uniform = bool((self._bg == self._bg_max).all())
        self._expected = None

    @staticmethod
    def _banded(prob):
        """The candidates in bands of p within a factor 2: (indices, p, band's largest p, all equal).

        Drawn at the largest p of the whole support and thinned, a field
        that falls off from a control point would draw many times the bits
        it keeps (15 times on the paper scene); in bands, at most twice.
        Candidates below ``p_max / 2**BANDS`` share the last band.
        """
        if not len(prob):
            return []
        band = np.floor(-np.log2(prob / prob.max())).astype(np.int64)
        np.clip(band, 0, BANDS - 1, out=band)
        order = np.argsort(band, kind="stable")  # ascending candidate index within a band
        edges = np.searchsorted(band[order], np.arange(BANDS + 1))
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            if b > a:
                idx = order[a:b]
                p = prob[idx]
                p_max = float(p.max())
                out.append((idx, p, p_max, bool((p == p_max).all())))
        return out

    @property
    def empty(self):
        """True when no cell can ever be chosen."""
        return len(self._cand) == 0 and len(self._bg) == 0

    @property
    def expected(self):
        """Expected number of bits chosen in one step."""
        if self._expected is None:
            self._expected = float(self._prob.sum()) + float(self._bg.sum()) * (self.n_cells - len(self._support) // 3)
        return self._expected

    def draw(self, rng, steps=1):
        """Draw the chosen bits of ``steps`` steps: for each, the support's, then the background's.

        The steps are drawn as one sequence (a few NumPy calls in all), so
        many steps of a small lattice cost little more than one.

        Parameters
        ----------
        rng : numpy.random.Generator
        steps : int

        Returns
        -------
        list of list of numpy.ndarray of int64
            For each step, one array per stratum that can choose anything:
            sorted, distinct positions (see the module notes); the strata
            are disjoint.
        """
        out = [[] for _ in range(steps)]
        c = len(self._cand)
        if c:
            keys = []  # step * c + index into the sorted candidates
            for idx, p, p_max, uniform in self._bands:
                n = len(idx)
                pick = bernoulli_positions(rng, steps * n, p_max)
                step = pick // n
                pick -= step * n
                if not uniform and len(pick):
                    keep = rng.random(len(pick)) * p_max < p[pick]
                    pick, step = pick[keep], step[keep]
                keys.append(step * c + idx[pick])
            key = np.sort(np.concatenate(keys), kind="stable") if len(keys) > 1 else keys[0]
            step = key // c
            self._deal(out, self._cand[key - step * c], step if steps > 1 else None)
        if len(self._bg):
            m, layer, space = len(self._bg), self._layer, len(self._bg) * self.n_cells
            # over the m drawn channels only: x + nx * (y + ny * (j + m * z))
            pos = bernoulli_positions(rng, steps * space, self._bg_max)
            step = None
            if steps > 1:
                step = pos // space
                pos -= step * space
            if m < 3 or not self._bg_uniform:
                q = pos // layer
                z = q // m
                j = q - z * m
                if not self._bg_uniform and len(pos):
                    keep = rng.random(len(pos)) * self._bg_max < self._bg[j]
                    pos, q, z, j = pos[keep], q[keep], z[keep], j[keep]
                    step = None if step is None else step[keep]
                if m < 3:
                    pos = pos + layer * (self._bg_channels[j] + 3 * z - q)
            if len(self._support):  # the support has its own probabilities
                at = np.minimum(np.searchsorted(self._support, pos), len(self._support) - 1)
                keep = self._support[at] != pos
                pos = pos[keep]
                step = None if step is None else step[keep]
            self._deal(out, pos, step)
        return out

    @staticmethod
    def _deal(out, pos, step):
        """Append each step's run of ``pos`` (sorted by ``step``, then position) to ``out``."""
        if step is None:
            out[0].append(pos)
            return
        edges = np.searchsorted(step, np.arange(1, len(out)))
        for lst, run in zip(out, np.split(pos, edges)):
            lst.append(run)


#: below this many bits ufunc.at sets them all (its cost per bit is higher, but it needs no test for repeated words)
SMALL = 2048
#: lattices with at most this many positions (3 a cell) get a lookup table of
#: every position's word and bit (24 bytes a position), which saves half the
#: NumPy calls of a step's seeding, which dominate on small lattices
TABLE_POSITIONS = 1 << 18
_BITS = np.left_shift(np.uint64(1), np.arange(64, dtype=np.uint64))


class SeedTarget:
    """Sets chosen bits in the state arrays of one lattice (internal layout of :mod:`.bitplane`).

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    t_ext : int
        Lifetime; with T_ext > 0 the bits of locked cells are left off.
    """

    def __init__(self, shape, t_ext):
        nx, ny, nz = (int(v) for v in shape)
        self.nx, self.nyp = nx, ny + 2 * HALO
        self.locked = int(t_ext) > 0
        plane = nz * (words_per_row(nx) + 1) * self.nyp
        # flat word of x-word 0 of row y + ny * (ch + 3 z), in its plane and in the lock plane
        z, ch, y = np.meshgrid(np.arange(nz), np.arange(3), np.arange(ny), indexing="ij")
        start = z * (words_per_row(nx) + 1) * self.nyp + HALO + y
        seeded = np.array((rules.HUM, rules.ACT, rules.EXT), np.int64)
        self._row_word = (seeded[ch] * plane + start).reshape(-1)
        self._row_delta = ((rules.LOCK - seeded[ch]) * plane).reshape(-1)  # to the lock plane
        self._words = words_per_row(nx)
        self._word_of = self._bit_of = self._lock_of = None
        if 3 * nx * ny * nz <= TABLE_POSITIONS:  # the same, for every position at once
            pos = np.arange(3 * nx * ny * nz, dtype=np.int64)
            row, x = np.divmod(pos, nx)
            self._word_of = self._row_word[row] + (x >> 6) * self.nyp
            self._bit_of = _BITS[x & 63]
            self._lock_of = self._word_of + self._row_delta[row]

    def apply(self, flat, pos):
        """Turn on the bits at sorted, distinct positions ``pos`` of the state ``flat`` (one state array, flattened)."""
        if not len(pos):
            return
        if self._word_of is not None:  # small lattice: one lookup a position
            word = np.take(self._word_of, pos)
            bit = np.take(self._bit_of, pos)
            lock = np.take(self._lock_of, pos) if self.locked else None
        else:
            row = pos // self.nx
            x = pos - row * self.nx
            word = np.take(self._row_word, row)
            if self._words > 1:
                xw = x >> 6
                xw *= self.nyp
                word += xw
            bit = np.take(_BITS, x & 63)
            lock = word + np.take(self._row_delta, row) if self.locked else None
        if lock is not None:
            lock = np.take(flat, lock)
            np.bitwise_and(lock, bit, out=lock)
            np.bitwise_xor(bit, lock, out=bit)  # bit & ~lock
        if len(word) < SMALL:
            np.bitwise_or.at(flat, word, bit)
            return
        # bits of one word are neighbors in the sorted positions; a fancy
        # |= keeps the bit of only one of them, so the few runs of repeated
        # words are ORed again, with ufunc.at (OR-ing a bit twice is harmless)
        flat[word] |= bit
        again = np.flatnonzero(word[1:] == word[:-1])
        if len(again):
            again = np.concatenate([again, again + 1])
            np.bitwise_or.at(flat, word[again], bit[again])
