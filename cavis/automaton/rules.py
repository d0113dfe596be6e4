"""The step kernel: the transition rules on bit-planes (docs/method.md, 'The transition rules').

The bits of a cell (docs/method.md, 'Cell state') live in bit-planes (layout:
:mod:`cavis.automaton.bitplane`), all planes of a state in one array
``(nplanes, nz, nw + 1, ny + 4)`` in the order of :data:`PLANES`, followed by
``L`` (the lock mask ``cld & (age < T_ext)``) when ``T_ext > 0``. ``age``
matters only while a cell is locked, so it is kept as a ring of ``T_ext``
planes ``N_k``, the clouds that formed k steps ago (disjoint, their union is
``L``; every other cloud cell has age T_ext). A step writes the newest clouds
over the oldest (``StepKernel._age``) and renames the others.

How it is fast
--------------
- ``f`` may include the cell itself: ``act'`` and ``ext'`` are ANDed with
  ``~act`` and ``~ext``, so the center never matters. That lets the x part
  reuse one partial OR: ``a = v | v[x-1]``, then ``f_x = a[x-1] | a[x+2]``
  (three shifts with carries instead of four); y does the same with
  ``b = v | v[y+1]``.
- ``act`` and ``ext`` are adjacent planes, so every step of ``f`` is one NumPy
  call on both. ``act' = hum' & f(act)`` reuses ``hum' = hum & ~act``.
- Every neighbor is a fixed offset in the flattened planes (the guard row of
  each slice takes the carries out of the last word), so every operation is
  one NumPy call on contiguous memory (strided views cost NumPy several times
  more), writing into preallocated scratch (``out=``). The lattice is
  processed in z-blocks that keep the working set in L2 cache. A step reads
  one state array and writes the other, so blocks are independent.
- The calls of a run are built once, as ``(ufunc, *views)`` tuples on fixed
  views of the state and scratch arrays, and replayed each step: slicing
  and keyword handling cost more than a call's work on small lattices
  (80x80x10 ran 1.8 times faster replayed). The four calls of the age ring
  are made directly, so the programs do not multiply with T_ext.
- Lock fast path: in every state reachable by the rules and seeding, a locked
  cell is a fresh cloud with ``hum = act = ext = 0`` (it formed from ``act``,
  which turned ``act`` and ``hum`` off, and seeding skips locked cells). Then
  the plain rules already keep ``hum, act, cld`` of locked cells, and only
  ``ext'`` needs ``cld & ~L``. A state set from outside that breaks this
  invariant runs the general kernel, which selects old bits under ``L``.
"""

from __future__ import annotations

import numpy as np

from ..scene import BOUNDARIES  # noqa: F401  (the boundaries this module implements, read here by its callers)
from ..limits import BLOCK_WORDS, n_planes  # noqa: F401  (the layout, defined where the memory estimates are)
from .bitplane import HALO, WORD, words_per_row

#: the cell bits, in their storage order (act, ext adjacent; hum, cld adjacent)
PLANES = ("act", "ext", "hum", "cld")
ACT, EXT, HUM, CLD, LOCK = 0, 1, 2, 3, 4
#: compiled runs a kernel keeps (one per state array pair and z range in use)
MAX_PROGRAMS = 64


def _call(ufunc, *args):
    """Run a kernel call at once (the ``emit`` of calls not compiled)."""
    ufunc(*args)


class _Scratch:
    """Temporaries for one z-block of up to ``n`` words a plane."""

    def __init__(self, n):
        self.f = np.zeros((2, n), np.uint64)  # f(act), f(ext)
        self.s = np.zeros_like(self.f)
        self.c = np.zeros_like(self.f)
        self.n = np.zeros_like(self.f)
        self.t = np.zeros((1, n), np.uint64)

    def take(self, n):
        """Views for a block of ``n`` words a plane."""
        return (self.f[:, :n], self.s[:, :n], self.c[:, :n], self.n[:, :n], self.t[:, :n])


class StepKernel:
    """One step of the rules from a state array to another, in cache-sized z-blocks.

    A step reads one state array and writes the other, so any z range can be
    computed on its own (:meth:`run`).

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    t_ext : int
        Lifetime T_ext >= 0.
    periodic : bool
        Wrap x and y (boundary ``"periodic-xy"``); otherwise outside cells read 0.
    block_words : int
        Target words per plane in one z-block.
    """

    def __init__(self, shape, t_ext, periodic, *, block_words=BLOCK_WORDS):
        self.nx, self.ny, self.nz = (int(s) for s in shape)
        self.t_ext = int(t_ext)
        self.periodic = bool(periodic)
        self.nw = words_per_row(self.nx)
        self.nyp = self.ny + 2 * HALO
        self.slice = (self.nw + 1) * self.nyp  # words of one z-slice of a plane
        self.nplanes = n_planes(self.t_ext)
        self.zb = max(1, min(self.nz, int(block_words) // self.slice))  # slices a block
        self._scratch = _Scratch(self.zb * self.slice)
        self._programs = {}  # compiled runs, see _compile
        ny = self.ny
        self._halo_lo = HALO + (np.arange(-HALO, 0) % ny)
        self._halo_hi = HALO + (np.arange(ny, ny + HALO) % ny)

    def allocate(self, planes=None):
        """Return zeroed planes ``(planes, nz, nw + 1, ny + 4)`` (default: one state array)."""
        n = self.nplanes if planes is None else planes
        return np.zeros((n, self.nz, self.nw + 1, self.nyp), np.uint64)

    def step(self, cur, nxt, oldest=None, *, general=False):
        """Apply the rules to state ``cur``, writing state ``nxt`` (:meth:`refresh_halo`, then :meth:`run` on all z)."""
        self.refresh_halo(cur)
        self.run(cur, nxt, oldest, 0, self.nz, general=general)

    def refresh_halo(self, cur):
        """Copy the wrapped y cells of act and ext into ``cur``'s halos (periodic only; before :meth:`run`)."""
        if self.periodic:
            ae = cur[ACT : EXT + 1]
            ae[..., :HALO] = ae[..., self._halo_lo]
            ae[..., HALO + self.ny :] = ae[..., self._halo_hi]

    def run(self, cur, nxt, oldest, z0, z1, *, general=False):
        """Apply the rules to slices ``z0:z1`` of ``cur``, writing those of ``nxt``.

        Parameters
        ----------
        cur, nxt : numpy.ndarray
            Arrays from :meth:`allocate` (distinct); ``cur``'s halos must be
            fresh (:meth:`refresh_halo`). Slices of ``cur`` outside ``z0:z1``
            are read (z neighbors), never written.
        oldest : numpy.ndarray, optional
            With T_ext > 0: the ring plane ``N_{T-1}`` (one plane of
            :meth:`allocate`); its slices ``z0:z1`` are overwritten with ``N_0'``.
        z0, z1 : int
            The z range, ``0 <= z0 < z1 <= nz``.
        general : bool
            Use the general lock kernel (needed when a locked cell may hold
            ``hum``, ``act`` or ``ext``; see the module notes).
        """
        key = (id(cur), id(nxt), z0, z1, general)
        entry = self._programs.get(key)
        if entry is None:
            if len(self._programs) >= MAX_PROGRAMS:
                self._programs.clear()
            # the entry holds the arrays themselves, so their ids stay theirs
            entry = self._programs[key] = (cur, nxt, self._compile(cur, nxt, z0, z1, general))
        ring = None if oldest is None else oldest.reshape(-1)
        for ops, pb, qb, w0, w1 in entry[2]:
            for op in ops:
                op[0](*op[1:])
            if ring is not None:  # called directly: T_ext ring planes would need 2 T_ext programs
                self._age(_call, pb, qb, ring[w0:w1])

    def _compile(self, cur, nxt, z0, z1, general):
        """The NumPy calls of :meth:`run` but the ring's, per block, as ``(ufunc, *inputs, out)`` tuples on fixed views.

        Returns
        -------
        list of tuple
            Per z-block: (calls, its views of ``cur`` and ``nxt``, its first
            and past-the-end word in a plane).
        """
        blocks = []
        sl = self.slice
        curf = cur.reshape(self.nplanes, -1)
        nxtf = nxt.reshape(self.nplanes, -1)
        for b0 in range(z0, z1, self.zb):
            b1 = min(b0 + self.zb, z1)
            program = []
            emit = lambda *op, program=program: program.append(op)  # noqa: E731
            f, s, c, n, t = self._scratch.take((b1 - b0) * sl)
            self._neighbor_or(emit, curf, b0, b1, f, s, c)
            pb, qb = curf[:, b0 * sl : b1 * sl], nxtf[:, b0 * sl : b1 * sl]
            if self.t_ext == 0:
                self._plain(emit, pb, qb, f, n, t, False)
            elif general:
                self._general(emit, pb, qb, f, n)
            else:
                self._plain(emit, pb, qb, f, n, t, True)
            blocks.append((program, pb, qb, b0 * sl, b1 * sl))
        return blocks

    # ------------------------------------------------------------------
    def _neighbor_or(self, emit, curf, z0, z1, f, s, c):
        """``f = f(act), f(ext)`` (center included) for slices ``z0:z1``, on flattened planes."""
        sl, r = self.slice, self.nyp  # offsets of one z-slice, one word row
        ae = curf[ACT : EXT + 1]
        v = ae[:, z0 * sl : z1 * sl]
        # x: a = v | v[x-1]  (shift left one bit; bit 63 carries into the next
        # word row; a row's first word reads the zero guard row before it)
        emit(np.left_shift, v, 1, s)
        emit(np.right_shift, v[:, :-r], 63, c[:, r:])
        emit(np.bitwise_or, s[:, r:], c[:, r:], s[:, r:])
        emit(np.bitwise_or, s, v, s)
        # f = a[x-1] | a[x+2]  (the guard row of a holds a[64 nw] = v[64 nw - 1])
        emit(np.left_shift, s, 1, f)
        emit(np.right_shift, s[:, :-r], 63, c[:, r:])
        emit(np.bitwise_or, f[:, r:], c[:, r:], f[:, r:])
        emit(np.right_shift, s, 2, c)
        emit(np.bitwise_or, f, c, f)
        emit(np.left_shift, s[:, r:], 62, c[:, :-r])
        emit(np.bitwise_or, f[:, :-r], c[:, :-r], f[:, :-r])
        if self.periodic and self.nx > 1:
            self._wrap_x(emit, v, f, c, s, z1 - z0)  # a is no longer needed
        # y: b = v | v[y+1]; f |= b[y-2] | b[y+1]  (what crosses a row end
        # lands in halo cells, which no real cell reads)
        emit(np.bitwise_or, v[:, :-1], v[:, 1:], s[:, :-1])
        emit(np.bitwise_or, f[:, 2:], s[:, :-2], f[:, 2:])
        emit(np.bitwise_or, f[:, :-2], s[:, 1:-1], f[:, :-2])
        # z: f |= v[z-1] | v[z+1] | v[z-2]  (outside z reads 0)
        for dz in (-1, 1, -2):
            lo, hi = max(z0, -dz), min(z1, self.nz - dz)
            if lo < hi:
                tgt = f[:, (lo - z0) * sl : (hi - z0) * sl]
                emit(np.bitwise_or, tgt, ae[:, (lo + dz) * sl : (hi + dz) * sl], tgt)

    def _wrap_x(self, emit, v, f, c, s, zb):
        """Add the x neighbors that wrap around (periodic), for cells 0, 1, nx-2, nx-1."""
        nx, shape = self.nx, (2, zb, self.nw + 1, self.nyp)
        v, f = v.reshape(shape), f.reshape(shape)
        t1, t2 = c.reshape(shape)[:, :, 0], s.reshape(shape)[:, :, 0]

        def bit(x, out):
            w, b = divmod(x, WORD)
            emit(np.right_shift, v[:, :, w], b, out)
            emit(np.bitwise_and, out, 1, out)

        def add(x, t):
            w, b = divmod(x, WORD)
            emit(np.left_shift, t, b, t)
            emit(np.bitwise_or, f[:, :, w], t, f[:, :, w])

        # cell 0 reads nx-1 and nx-2, cell 1 reads nx-1 (two to its left)
        bit(nx - 1, t1)
        bit(nx - 2, t2)
        emit(np.bitwise_or, t1, t2, t2)
        add(0, t2)
        add(1, t1)
        # cell nx-1 reads 0 and 1, cell nx-2 reads 0 (two to its right)
        bit(0, t1)
        bit(1, t2)
        emit(np.bitwise_or, t1, t2, t2)
        add(nx - 1, t2)
        add(nx - 2, t1)

    # ------------------------------------------------------------------
    @staticmethod
    def _plain(emit, pb, qb, f, n, t, locked):
        """The plain rules (``locked``: with ``ext'`` masked by ``~L``, the fast lock path)."""
        emit(np.invert, pb[ACT : EXT + 1], n)  # ~act, ~ext
        emit(np.bitwise_and, pb[HUM], n[0], qb[HUM])  # hum' = hum & ~act
        emit(np.bitwise_and, f[0], qb[HUM], qb[ACT])  # act' = ~act & hum & f(act) = hum' & f(act)
        if locked:
            emit(np.bitwise_xor, pb[CLD], pb[LOCK], t[0])  # cld & ~L (L is inside cld)
            emit(np.bitwise_and, t[0], n[1], t[0])
        else:
            emit(np.bitwise_and, pb[CLD], n[1], t[0])
        emit(np.bitwise_and, f[1], t[0], qb[EXT])  # ext' = ~ext & cld (& ~L) & f(ext)
        emit(np.bitwise_or, pb[CLD], pb[ACT], qb[CLD])
        emit(np.bitwise_and, qb[CLD], n[1], qb[CLD])  # cld' = ~ext & (cld | act)

    @staticmethod
    def _general(emit, pb, qb, f, n):
        """The rules with the lock applied to every bit (any state)."""
        lock = pb[LOCK]
        emit(np.invert, pb[ACT : EXT + 1], n)
        emit(np.bitwise_and, f, pb[HUM : CLD + 1], f)
        emit(np.bitwise_and, f, n, f)  # act', ext' of unlocked cells
        emit(np.bitwise_or, pb[CLD], pb[ACT], qb[CLD])
        emit(np.bitwise_and, qb[CLD], n[1], qb[CLD])
        emit(np.bitwise_or, qb[CLD], lock, qb[CLD])
        emit(np.bitwise_or, n[0], lock, n[0])
        emit(np.bitwise_and, pb[HUM], n[0], qb[HUM])
        # new ^ ((new ^ old) & L): old bits where locked
        emit(np.bitwise_xor, f, pb[ACT : EXT + 1], n)
        emit(np.bitwise_and, n, lock, n)
        emit(np.bitwise_xor, f, n, qb[ACT : EXT + 1])

    @staticmethod
    def _age(emit, pb, qb, oldest):
        """The ring step: ``L' = (L ^ N_{T-1}) | N_0'`` with ``N_0' = cld' & ~cld`` written over ``N_{T-1}``."""
        emit(np.bitwise_xor, pb[LOCK], oldest, qb[LOCK])
        emit(np.bitwise_xor, pb[CLD], qb[CLD], oldest)
        emit(np.bitwise_and, oldest, qb[CLD], oldest)
        emit(np.bitwise_or, qb[LOCK], oldest, qb[LOCK])
